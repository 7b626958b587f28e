"""mkdocs hook: the docstrings' Sphinx roles (``:mod:`town_gym.vehicle.actions```) shown as code.

The docstrings are Google style with Sphinx cross-reference roles; mkdocstrings renders the
backticked target as code and leaves the role's name before it. This drops the name.
"""

import re

_ROLE = re.compile(r":(?:py:)?(?:mod|class|func|meth|attr|data|exc|obj|const|ref):(?=<code>)")


def on_page_content(html: str, **kwargs) -> str:
    """Remove the role names in front of inline code in a rendered page."""
    return _ROLE.sub("", html)
