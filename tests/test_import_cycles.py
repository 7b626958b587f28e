"""No import circle between the modules of town_gym, dreamer_plugin and cli.

Imports inside functions count (a lazy import only hides a circle); imports under
``if TYPE_CHECKING:`` do not (they never run). A module importing its own package (``from
town_gym.towns.opendrive import CARLA_TOWN_NAMES`` inside ``town_gym.towns.opendrive.carla_towns``) is not a
circle: Python imports a package before its modules anyway.
"""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("town_gym", "dreamer_plugin", "cli")


def module_files() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the packages."""
    mods = {}
    for pkg in PACKAGES:
        for p in (ROOT / pkg).rglob("*.py"):
            parts = p.relative_to(ROOT).with_suffix("").parts
            mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return mods


def _owner(name: str, mods: dict[str, Path]) -> str | None:
    """The module ``name`` refers to, or the nearest package above it (None: outside the packages)."""
    while name not in mods:
        if "." not in name:
            return None
        name = name.rsplit(".", 1)[0]
    return name


def imports_of(module: str, path: Path, mods: dict[str, Path]) -> set[str]:
    """The package modules ``module`` imports anywhere but under ``if TYPE_CHECKING:``."""
    tree = ast.parse(path.read_text())
    typing_only = {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for stmt in node.body
        for n in ast.walk(stmt)
    }
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    deps = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{up}.{base}" if base else up
            for alias in node.names:
                dep = _owner(f"{base}.{alias.name}", mods) or _owner(base, mods)
                if dep:
                    deps.add(dep)
        elif isinstance(node, ast.Import):
            deps |= {d for a in node.names if (d := _owner(a.name, mods))}
    # importing the module itself or a package above it is not a circle (see the module docstring)
    return {d for d in deps if d != module and not module.startswith(d + ".")}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One circle of ``graph`` as a path that ends where it starts, or None."""
    done: set[str] = set()

    def visit(node: str, path: list[str]) -> list[str] | None:
        if node in path:
            return [*path[path.index(node) :], node]
        if node in done:
            return None
        for dep in sorted(graph.get(node, ())):
            cycle = visit(dep, [*path, node])
            if cycle:
                return cycle
        done.add(node)
        return None

    for node in sorted(graph):
        cycle = visit(node, [])
        if cycle:
            return cycle
    return None


def test_find_cycle_finds_a_circle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_imports_inside_functions_count_and_typing_only_ones_do_not(tmp_path):
    src = tmp_path / "evaluation.py"
    src.write_text(
        "import numpy\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from cli import main\n\n"
        "def f():\n    from cli import protocol, environment as e\n    import cli.report\n"
    )
    mods = module_files()
    assert imports_of("cli.evaluation", src, mods) == {"cli.protocol", "cli.environment", "cli.report"}


def test_no_import_circle_between_modules():
    mods = module_files()
    assert {"town_gym.env", "dreamer_plugin.agent", "cli.main"} <= set(mods)
    graph = {m: imports_of(m, p, mods) for m, p in mods.items()}
    assert "town_gym.config" in graph["town_gym.env"]  # the graph sees real imports
    cycle = find_cycle(graph)
    assert cycle is None, " -> ".join(cycle)
