"""What the agent and a person see of a step.

The frozen per-step view (``step_view``), the observation types and their registry
(``observations``, ``state_observation``, ``camera/``), rendering for people (``render``) and the
map plot (``map_plot``); see ``docs/architecture.md``.
"""
