"""The model zoo: trained agents that ship with town-gym, each with its card.

Every agent is a folder of ``cli/zoo/agents/`` (package data: it installs with town-gym) shaped
like an evaluated run directory, less its checkpoints::

    cli/zoo/agents/NAME/
      weights.safetensors  the selected checkpoint's network weights only (data: no code runs on load)
      card.json            the facts `town-gym zoo --json` lists, the training command, the commit, ...
      card.md              the card for people: config, command, commit, curve, held-out table
      curve.png            source-town validation success (and training return) against steps
      config.yaml          the run's resolved configuration (the env the agent expects)
      selection.csv        the run's validation rows; selection.json: the selected checkpoint
      eval/                the held-out evaluation behind the card's table (episodes, aggregates, meta)

``zoo:NAME`` stands for such an agent wherever the ``town-gym`` command takes a run directory
(``eval``, ``video``, ``report``, ``drive --agent``): :func:`workspace` copies the agent into a
writable run directory (``runs/zoo/NAME`` by default), whose selected checkpoint is the weights
file, and the command runs there. :func:`load` returns the ready model in Python. The weights
file's sha256 is recorded in the card and checked on every load.

The zoo lives in ``cli/`` because an entry is a protocol artefact: weights plus the run config
that says which environment they expect, scored by the protocol's evaluation, for SB3 baselines
and Dreamer agents alike; only the CLI sees all of these (``dreamer_plugin`` knows neither the
environment nor SB3's algorithms, and ``town_gym`` has no torch). ``dreamer_plugin.load(path)``
reads a Dreamer weights file (the zoo's included) without the CLI.

Add an agent with ``town-gym zoo export RUN_DIR --name NAME --commit SHA`` (``cli/zoo_export.py``).
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cli.rundir import RunDir, atomic_write_json, read_run_file

#: Where the shipped agents live (one folder each).
ZOO_DIR = Path(__file__).parent / "agents"
#: The prefix that names a zoo agent in place of a run directory.
PREFIX = "zoo:"
WEIGHTS = "weights.safetensors"
CARD_JSON = "card.json"
CARD_MD = "card.md"
CURVE_PNG = "curve.png"
#: The file of a workspace that names the zoo agent it was copied from, and the weights' sha256.
MARKER = "zoo.json"
#: Where ``zoo:NAME`` is copied to when a command needs a writable run directory.
WORKSPACE_ROOT = Path("runs") / "zoo"
#: The keys of one agent in ``town-gym zoo --json``.
LISTED_KEYS = (
    "name",
    "algo",
    "observation",
    "map",
    "preset",
    "seed",
    "steps",
    "source_success_pct",
    "heldout_success_pct",
    "commit",
    "file",
    "sha256",
)
#: Size limits of the shipped files (they install with the package).
MAX_FILE_BYTES = 25 * 2**20
MAX_TOTAL_BYTES = 80 * 2**20


class ZooError(ValueError):
    """A bad zoo name, a damaged zoo file or an export that cannot be made (one line: what to do)."""


@dataclass(frozen=True)
class ZooEntry:
    """One shipped agent: its folder and its card (``card.json``)."""

    folder: Path
    card: Mapping[str, Any]

    @property
    def name(self) -> str:  # noqa: D102
        return str(self.card["name"])

    @property
    def weights(self) -> Path:  # noqa: D102
        return self.folder / str(self.card["file"])

    @property
    def sha256(self) -> str:  # noqa: D102
        return str(self.card["sha256"])

    @property
    def heldout_mean(self) -> float:
        """Mean held-out success over the card's towns [%]."""
        vals = [float(v) for v in self.card["heldout_success_pct"].values()]
        return sum(vals) / len(vals) if vals else 0.0

    def env_settings(self) -> dict[str, Any]:
        """The env settings the agent expects (its ``config.yaml`` as :meth:`RunDir.read_config` reads it).

        ``cli.environment.make_env(cli.environment.HELD_OUT_ENV_ID, entry.env_settings())`` builds
        its held-out env; settings whose default changed since it was trained keep its values.
        """
        return dict(RunDir(self.folder).read_config()["env"])

    def listing(self) -> dict[str, Any]:
        """The agent as ``town-gym zoo --json`` prints it (``file``: the installed weights' path)."""
        out = {k: self.card[k] for k in LISTED_KEYS}
        out["file"] = str(self.weights)
        return out


def is_zoo(spec: str | os.PathLike) -> bool:
    """Whether ``spec`` names a zoo agent (``zoo:NAME``) rather than a path."""
    return str(spec).startswith(PREFIX)


def _read_card(path: Path) -> dict[str, Any]:
    def parse(p: Path) -> dict[str, Any]:
        data = json.loads(p.read_text())
        missing = [k for k in (*LISTED_KEYS, "display") if k not in data]
        if missing:
            raise ValueError(f"no {', '.join(missing)} in it")
        return data

    return read_run_file(path, parse, "zoo card", "reinstall town-gym (or re-export the agent)")


def entries(folder: Path | None = None) -> list[ZooEntry]:
    """The shipped agents (of ``folder``, default :data:`ZOO_DIR`), by name."""
    folder = Path(ZOO_DIR if folder is None else folder)
    cards = sorted(folder.glob(f"*/{CARD_JSON}")) if folder.is_dir() else []
    # a dot folder is an export being written (cli/zoo_export.py), not an agent yet
    return [ZooEntry(p.parent, _read_card(p)) for p in cards if not p.parent.name.startswith(".")]


def get(spec: str, folder: Path | None = None) -> ZooEntry:
    """The agent ``spec`` names (``zoo:NAME`` or ``NAME``).

    Raises:
        ZooError: no such agent (the message lists the valid names).
    """
    name = str(spec).removeprefix(PREFIX)
    found = entries(folder)
    for e in found:
        if e.name == name:
            return e
    valid = ", ".join(PREFIX + e.name for e in found) or "none (the zoo is empty)"
    raise ZooError(f"unknown zoo agent {spec!r}; valid: {valid} (`town-gym zoo` lists them)")


def best(found: list[ZooEntry] | None = None) -> ZooEntry:
    """The agent the demo shows: a camera agent that completes held-out routes, else the best held-out.

    Camera agents come first (they see what the paper's agents see), but only one that completes
    some held-out route: the demo is there to show a car that drives the held-out towns, and a
    camera agent at 0 % there (``ppo_camera_carla`` drives its source towns, not Town03/Town04)
    would show the opposite. Then the highest mean held-out success, then source success.

    Raises:
        ZooError: the zoo is empty.
    """
    found = entries() if found is None else found
    if not found:
        raise ZooError(f"the zoo holds no agent ({ZOO_DIR} is empty); reinstall town-gym")
    return max(
        found,
        key=lambda e: (
            e.card["observation"] == "camera" and e.heldout_mean > 0,
            e.heldout_mean,
            float(e.card["source_success_pct"]),
        ),
    )


# --------------------------------------------------------------------------------------------
# loading


def sb3_classes() -> dict[str, type]:
    """The SB3 and sb3-contrib classes a zoo weights file may name (the registry's builtins), by name."""
    from cli import registry

    out = {}
    for spec in registry.algorithms().values():
        if spec.source == "builtin":
            cls = spec.load()
            out[cls.__name__] = cls
    return out


def _load_sb3(path: Path, agent: Mapping[str, Any], tensors: dict, device: str) -> Any:
    """Rebuild an SB3 model from a weights file's agent record (as SB3's ``load`` does, less pickle)."""
    from dreamer_plugin.weights import WeightsError, restore_policy

    classes = sb3_classes()
    cls = classes.get(str(agent["class"]))
    if cls is None:
        raise WeightsError(f"{path}: agent class {agent['class']!r} is not one of {', '.join(classes)}")
    kwargs = dict(agent.get("algo_kwargs") or {})
    model = cls(agent["policy"], env=None, device=device, _init_setup_model=False, **kwargs)
    return restore_policy(model, agent, tensors, path)


def load_weights(path: str | os.PathLike, sha256: str | None = None, device: str = "auto") -> Any:
    """A ready model from a weights file (a Dreamer agent or an SB3 model), its sha256 checked when given.

    Raises:
        ZooError: the file is missing or damaged, its sha256 differs, or it describes no known agent.
    """
    from dreamer_plugin.weights import (
        WeightsError,
        agent_metadata,
        build_agent,
        is_dreamer_agent,
        read_tensors,
    )

    path = Path(path)
    try:
        tensors, meta = read_tensors(path, sha256)
        agent = agent_metadata(meta, path)
        if is_dreamer_agent(agent):
            return build_agent(path, agent, tensors, device)
        return _load_sb3(path, agent, tensors, device)
    except WeightsError as e:
        raise ZooError(str(e)) from e


def load(spec: str, device: str = "auto") -> Any:
    """The ready model of zoo agent ``spec`` (``"zoo:NAME"``): ``model.predict(obs, state, episode_start)``.

    A Dreamer agent comes back as its ``dreamer_plugin`` class, an SB3 baseline as its SB3 class
    (``PPO``), rebuilt from the card's weights file without unpickling anything. Build its env
    with ``cli.environment.make_env(env_id, get(spec).env_settings())``.

    Raises:
        ZooError: an unknown name (the message lists the valid ones) or a damaged file.
    """
    entry = get(spec)
    return load_weights(entry.weights, entry.sha256, device)


# --------------------------------------------------------------------------------------------
# a zoo agent as a run directory


def recorded_sha256(rd: RunDir) -> str | None:
    """The weights' sha256 a workspace's marker records (None: not a zoo workspace)."""
    marker = rd.root / MARKER
    if not marker.is_file():
        return None
    return read_run_file(
        marker,
        lambda p: str(json.loads(p.read_text())["sha256"]),
        "zoo marker",
        f"delete {rd.root} and run the command with zoo:NAME again",
    )


def workspace(spec: str, root: Path | None = None) -> RunDir:
    """The writable run directory of zoo agent ``spec``: ``root/NAME`` (``runs/zoo/NAME`` by default).

    The first call copies the agent's folder there (weights checked against the card's sha256)
    with its shipped evaluation, so the run is ``evaluated``; later calls reuse it while it holds
    the same weights, and a copy of other weights (an older zoo) is replaced.

    Raises:
        ZooError: an unknown name, a damaged weights file, or ``root/NAME`` holding something else.
    """
    from dreamer_plugin.weights import sha256_of

    entry = get(spec)
    folder = Path(WORKSPACE_ROOT if root is None else root) / entry.name
    rd = RunDir(folder)
    if (folder / MARKER).is_file():
        if recorded_sha256(rd) == entry.sha256 and (folder / WEIGHTS).is_file():
            return rd
        shutil.rmtree(folder)
    elif folder.exists() and any(folder.iterdir()):
        raise ZooError(
            f"{folder} exists and is not a copy of zoo agent {entry.name}; move it or pick another folder"
        )
    got = sha256_of(entry.weights)
    if got != entry.sha256:
        raise ZooError(
            f"{entry.weights}: sha256 {got[:12]}... differs from the card's {entry.sha256[:12]}...: "
            "the file is damaged or was replaced; reinstall town-gym"
        )
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = folder.parent / f".{entry.name}.zoo.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        shutil.copytree(entry.folder, tmp)
        copied = RunDir(tmp)
        copied.set_status("evaluated", **copied.read_eval_meta())
        atomic_write_json(
            tmp / MARKER, {"name": entry.name, "sha256": entry.sha256, "from": str(entry.folder)}
        )
        if folder.exists():
            folder.rmdir()
        os.replace(tmp, folder)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return rd
