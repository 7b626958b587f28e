"""The driving task's rules.

When an episode ends (``termination``), what it pays (``reward``) and what it reports (``metrics``);
the layer above the base modules (``docs/architecture.md``).
"""
