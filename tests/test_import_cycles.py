"""No import circle between the modules of town_gym, dreamer_plugin and cli, and town_gym's layers.

Every import counts: inside functions (a lazy import only hides a circle) and under ``if
TYPE_CHECKING:`` (a type-only import still ties the two modules' meaning together). A module
importing its own package (``from town_gym.towns.opendrive import CARLA_TOWN_NAMES`` inside
``town_gym.towns.opendrive.carla_towns``) is not a circle: Python imports a package before its
modules anyway.

Three checks: no circle between modules; inside every package, no circle between its folders and
modules taken whole (``towns.layouts`` and ``towns.opendrive`` may not import each other both
ways); and town_gym's folders stand in the layers of ``docs/architecture.md``, a lower one never
importing a higher one. A ``__main__`` module is a command: nothing imports it, and it may import
any layer.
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
    """The package modules ``module`` imports anywhere (in functions and under ``if TYPE_CHECKING:``)."""
    tree = ast.parse(path.read_text())
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    deps = set()
    for node in ast.walk(tree):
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


def test_imports_inside_functions_and_typing_only_ones_count(tmp_path):
    src = tmp_path / "evaluation.py"
    src.write_text(
        "import numpy\nfrom typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from cli import main\n\n"
        "def f():\n    from cli import protocol, environment as e\n    import cli.report\n"
    )
    mods = module_files()
    expected = {"cli.main", "cli.protocol", "cli.environment", "cli.report"}
    assert imports_of("cli.evaluation", src, mods) == expected


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports, for every module of the packages."""
    mods = module_files()
    return {m: imports_of(m, p, mods) for m, p in mods.items()}


def test_no_import_circle_between_modules():
    graph = import_graph()
    assert {"town_gym.env", "dreamer_plugin.agent", "cli.main"} <= set(graph)
    assert "town_gym.config" in graph["town_gym.env"]  # the graph sees real imports
    assert "town_gym.road_users.pedestrians" in graph["town_gym.road_users.traffic"]  # and type-only ones
    cycle = find_cycle(graph)
    assert cycle is None, " -> ".join(cycle)


def _is_command(module: str) -> bool:
    return module.rsplit(".", 1)[-1] == "__main__"


def folder_graph(graph: dict[str, set[str]], package: str) -> dict[str, set[str]]:
    """The imports between the direct members of ``package`` (a folder taken whole, or a module)."""
    def member(module: str) -> str | None:
        if not module.startswith(package + "."):
            return None
        return f"{package}.{module[len(package) + 1:].split('.')[0]}"

    out: dict[str, set[str]] = {}
    for module, deps in graph.items():
        a = member(module)
        if a is None or _is_command(module):
            continue
        out.setdefault(a, set()).update(b for d in deps if (b := member(d)) not in (None, a))
    return out


def test_find_cycle_in_a_folder_graph():
    graph = {"p.a.x": {"p.b.y"}, "p.b.y": set(), "p.b.z": {"p.a"}, "p.a": set(), "p.c.__main__": {"p.a.x"}}
    assert folder_graph(graph, "p") == {"p.a": {"p.b"}, "p.b": {"p.a"}}
    assert find_cycle(folder_graph(graph, "p")) == ["p.a", "p.b", "p.a"]


def test_no_import_circle_between_the_folders_of_any_package():
    graph = import_graph()
    packages = [m for m, p in module_files().items() if p.name == "__init__.py"]
    assert {"town_gym", "town_gym.towns", "town_gym.views.camera", "dreamer_plugin.auxiliary"} <= set(
        packages
    )
    for package in packages:
        cycle = find_cycle(folder_graph(graph, package))
        assert cycle is None, f"inside {package}: " + " -> ".join(cycle)


LAYERS: tuple[tuple[str, ...], ...] = (
    ("town_gym.angles", "town_gym.atomic_write", "town_gym.quiet_highway_env"),
    ("town_gym.task",),
    ("town_gym.vehicle",),
    ("town_gym.road",),
    ("town_gym.road_users",),
    ("town_gym.routes",),
    ("town_gym.towns",),
    ("town_gym.views",),
    ("town_gym.config",),
    ("town_gym.env", "town_gym.route_difficulty", "town_gym"),
)
"""town_gym's layers from the ground up, as the table of docs/architecture.md gives them: a module
may import its own layer's folder and the layers below, never one above."""


def layer_of(module: str) -> int | None:
    """The layer of a town_gym module: that of the longest entry of :data:`LAYERS` it lies in."""
    best = None
    for k, names in enumerate(LAYERS):
        for name in names:
            inside = module == name or (name != "town_gym" and module.startswith(name + "."))
            if inside and (best is None or len(name) > len(best[1])):
                best = (k, name)
    return None if best is None else best[0]


def test_the_layers_cover_town_gym_and_name_its_folders():
    assert layer_of("town_gym.views.camera.renderer") == 7
    assert layer_of("town_gym") == 9 and layer_of("town_gym.env") == 9
    assert layer_of("dreamer_plugin.agent") is None
    unplaced = sorted(m for m in import_graph() if m.startswith("town_gym.") and layer_of(m) is None)
    assert not unplaced, f"place these modules in a layer of LAYERS and docs/architecture.md: {unplaced}"


def test_no_town_gym_import_runs_up_a_layer():
    graph = import_graph()
    upward = sorted(
        f"{m} (layer {layer_of(m)}) -> {d} (layer {layer_of(d)})"
        for m, deps in graph.items()
        if m.startswith("town_gym") and not _is_command(m)
        for d in deps
        if d.startswith("town_gym") and layer_of(d) > layer_of(m)
    )
    assert not upward, "imports running up a layer:\n" + "\n".join(upward)
