"""town-gym: CARLA's Town03-06 as Gymnasium environments for zero-shot cross-town transfer.

Importing the package registers the environments with Gymnasium. The towns are CARLA's real
road networks ("CARLA Simulator, Computer Vision Center (CVC), UAB"), converted from their
OpenDRIVE files by :mod:`town_gym.towns.opendrive`:

==========================  ==========================================
id                          towns (sampled uniformly at each reset)
==========================  ==========================================
``TownGym/Town03-v0``       Town03 (held-out)
``TownGym/Town04-v0``       Town04 (held-out)
``TownGym/Town05-v0``       Town05 (source, domain label 0)
``TownGym/Town06-v0``       Town06 (source, domain label 1)
``TownGym/SourceTowns-v0``  Town05, Town06
``TownGym/HeldOutTowns-v0`` Town03, Town04
==========================  ==========================================

``gym.make(..., map="builtin")`` on these ids loads the hand-built look-alike of each town
instead, the default map of town-gym before CARLA's towns were converted
(``town-gym train ... --set env.map=builtin``; :attr:`town_gym.config.EnvConfig.map`).

The real towns by their explicit names (``info["town"]`` is ``"CarlaTown05"``; ``map`` does
not change them):

================================  ==============================================
id                                towns
================================  ==============================================
``TownGym/CarlaTown01-v0`` ...    one real town each, Town01-Town07
``TownGym/CarlaSourceTowns-v0``   CarlaTown05, CarlaTown06 (the paper's source towns)
``TownGym/CarlaHeldOutTowns-v0``  CarlaTown03, CarlaTown04 (the paper's held-out towns)
``TownGym/CarlaExtraTowns-v0``    CarlaTown01, CarlaTown02, CarlaTown07 (additional held-out towns)
================================  ==============================================

``gym.make("town_gym:TownGym/Town05-v0")`` imports the package first, so it also works in
subprocess vector envs.

Importing the package changes nothing else in the process (no environment variables). On a
machine without a display, ``render_mode="human"`` and ``town-gym drive`` render offscreen and
warn once (``town_gym.views.render.init_pygame_display``); ``render_mode="rgb_array"`` and the camera
need no display at all.
"""

from gymnasium.envs.registration import WrapperSpec, register, registry

from town_gym.task.termination import MAX_STEPS
from town_gym.towns.opendrive import CARLA_TOWN_NAMES

__version__ = "0.1.0"
"""The package version, written only here (pyproject.toml reads it)."""

ENV_TOWNS: dict[str, tuple[str, ...]] = {
    "TownGym/Town03-v0": ("Town03",),
    "TownGym/Town04-v0": ("Town04",),
    "TownGym/Town05-v0": ("Town05",),
    "TownGym/Town06-v0": ("Town06",),
    "TownGym/SourceTowns-v0": ("Town05", "Town06"),
    "TownGym/HeldOutTowns-v0": ("Town03", "Town04"),
}
"""Registered environment ids and their town pools."""

# the real towns by their explicit names (EnvConfig.map does not change them)
ENV_TOWNS.update({f"TownGym/{t}-v0": (t,) for t in CARLA_TOWN_NAMES})
ENV_TOWNS["TownGym/CarlaSourceTowns-v0"] = ("CarlaTown05", "CarlaTown06")
ENV_TOWNS["TownGym/CarlaHeldOutTowns-v0"] = ("CarlaTown03", "CarlaTown04")
ENV_TOWNS["TownGym/CarlaExtraTowns-v0"] = ("CarlaTown01", "CarlaTown02", "CarlaTown07")

#: Outside Gymnasium's ``TimeLimit``: ``info["episode_metrics"]`` on a truncation it makes.
_END_METRICS = WrapperSpec("EpisodeEndMetrics", "town_gym.env:EpisodeEndMetrics", {})

for _env_id, _towns in ENV_TOWNS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="town_gym.env:TownDrivingEnv",
            kwargs={"towns": _towns},
            max_episode_steps=MAX_STEPS,
            additional_wrappers=(_END_METRICS,),
        )
