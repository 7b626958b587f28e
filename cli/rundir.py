"""Run-directory layout and atomic file writes.

A run directory holds everything a report needs, so tables can be rebuilt from files alone. Every
path of a run is a member of :class:`RunDir`, and this tree lists them all
(``tests/cli/test_rundir.py`` checks that no member is missing from it)::

    RUN_DIR/
      config.yaml                       resolved configuration (algorithm, seed, budget, hyperparameters, env)
      status.json                       lifecycle: configured -> training -> trained -> evaluated
      logs/                             the SB3 logger's folder of the first training process
      logs/progress.csv                 SB3 logger csv (training and validation scalars)
      logs/events.out.tfevents.*        tensorboard event files
      logs/config.json                  a DreamerV3 learner's resolved config (written by the agent)
      logs/resume_<N>/                  the same files, of the process that resumed from step N
      checkpoints/                      the selected and the latest (all: `--set keep_all_checkpoints=true`)
      checkpoints/step_<N>.zip          the model after N environment steps (one per validation)
      checkpoints/step_<N>.resume.npz   its resume state: random states, env episodes (cli.resume)
      checkpoints/step_<N>.replay.json  a DreamerV3 checkpoint's replay manifest
      checkpoints/replay/               the replay chunks the manifests list (DreamerV3)
      selection.csv                     one row per validation: step, success, ..., terminations, best
      selection.json                    the selected checkpoint and the rule that chose it
      eval/                             the held-out evaluation of the selected checkpoint
      eval/episodes.csv                 one row per held-out evaluation episode
      eval/aggregates.json              per-town aggregates of this seed
      eval/meta.json                    the evaluation's setting: seed, episodes, actions, start noise
      eval/shift_<label>/               a held-out shift's evaluation (`eval --set env.K=V`), the same files
      videos/                           `town-gym video`'s recordings
      run.lock                          held by the one process writing the run (cli.runlock)
      .replaced/                        the run `train --overwrite` replaces, until the first new checkpoint

The replay chunks are written by ``dreamer_plugin.replay``, which knows no run directory: it puts
them in ``replay/`` beside the manifest it is given (``chunk_dir``), and the CLI hands it
``checkpoints/step_<N>.replay.json``, so they land in :attr:`RunDir.replay_dir`.

Every file is written to a temporary file in the same folder (``.<name>.<random>.tmp``, created
with the process's umask like any other file) and then renamed over the target (``os.replace``),
so a crash never leaves a half-written file under its final name; :meth:`RunDir.remove_temporaries`
deletes what a killed process left behind.

Every file the CLI reads back goes through :func:`read_run_file`: a missing, truncated or malformed
file becomes one :class:`RunFileError` line that names the file and says what to do.
"""

from __future__ import annotations

import csv
import io
import json
import os
import pickle
import shutil
import zipfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, TypeVar

import yaml

from town_gym.atomic_write import atomic_write, is_temporary, temporary_path

STATUS_ORDER = ("configured", "training", "trained", "evaluated")

T = TypeVar("T")


class RunFileError(ValueError):
    """A file of a run directory is missing, unreadable or malformed (one line: the file, what to do).

    A ``ValueError``, so callers that treat bad input as ``ValueError`` keep working; the CLI's
    command group prints it as one error line (``cli.main``).
    """


#: What a parser may raise on a truncated or corrupt file (torch: RuntimeError; SB3: ValueError;
#: pickle: UnpicklingError, EOFError; zip: BadZipFile; yaml: YAMLError; json: ValueError).
_READ_ERRORS = (
    OSError,
    EOFError,
    ValueError,
    KeyError,
    TypeError,
    IndexError,
    AttributeError,
    ImportError,
    RuntimeError,
    yaml.YAMLError,
    zipfile.BadZipFile,
    pickle.UnpicklingError,
    csv.Error,
)


def read_run_file(path: Path, parse: Callable[[Path], T], what: str, fix: str) -> T:
    """``parse(path)``, turning any failure to read or parse the file into one :class:`RunFileError`.

    Args:
        path: the file.
        parse: reads and checks the file (raises on anything it cannot use).
        what: what the file is, for the message ("checkpoint", "selection record", ...).
        fix: what the user can do about it.

    Raises:
        RunFileError: ``"<path>: <what> is missing; <fix>"`` or
            ``"<path>: unreadable <what> (<error>); <fix>"``.
    """
    path = Path(path)
    try:
        return parse(path)
    except RunFileError:
        raise
    except FileNotFoundError as e:
        raise RunFileError(f"{path}: {what} is missing; {fix}") from e
    except _READ_ERRORS as e:
        lines = str(e).strip().splitlines()
        reason = lines[0].removeprefix("Error: ") if lines else ""
        reason = f"{type(e).__name__}: {reason}" if reason else type(e).__name__
        raise RunFileError(f"{path}: unreadable {what} ({reason}); {fix}") from e


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (mode from the umask)."""
    atomic_write(path, lambda f: f.write(data))


def atomic_write_text(path: Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: Path, obj: Any) -> None:
    """Write ``obj`` as indented JSON atomically."""
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def atomic_write_yaml(path: Path, obj: Any) -> None:
    """Write ``obj`` as YAML atomically."""
    atomic_write_text(path, yaml.safe_dump(obj, sort_keys=False))


def atomic_write_csv(path: Path, rows: Iterable[Mapping[str, Any]], fieldnames: list[str]) -> None:
    """Write dict rows as CSV atomically (columns in ``fieldnames`` order)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=fieldnames, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _csv_value(row.get(k, "")) for k in fieldnames})
    atomic_write_text(path, buf.getvalue())


def atomic_save(path: Path, save: Callable[[Path], None]) -> list[Path]:
    """Call ``save(tmp_path)`` in a private temporary folder, then rename its files into place.

    ``save`` writes the file it is given (for example ``model.save``) and may write side files next
    to it (a checkpoint's ``<stem>.config.json``); every file it leaves in the temporary folder is
    renamed into ``path``'s folder under the same name, the main file last. Nothing appears under
    a final name before it is complete.

    Returns:
        The final paths, the main file last.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmpdir = temporary_path(path)
    tmpdir.mkdir()
    try:
        try:
            save(tmpdir / path.name)
        except OSError as e:  # a full disk says [Errno 28] and no more: name the file
            if e.filename is None and e.errno is not None:
                raise type(e)(e.errno, e.strerror, str(path)) from e
            raise
        produced = sorted(p for p in tmpdir.iterdir() if p.is_file())
        if tmpdir / path.name not in produced:
            raise FileNotFoundError(f"saving {path} wrote no file at the path it was given")
        produced.remove(tmpdir / path.name)
        out = []
        for p in [*produced, tmpdir / path.name]:
            os.replace(p, path.parent / p.name)
            out.append(path.parent / p.name)
        return out
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def read_csv(
    path: Path,
    what: str = "CSV file",
    fix: str = "delete it and rerun the command that wrote it",
    required: Sequence[str] = (),
) -> list[dict[str, str]]:
    """Read a CSV file into dict rows (values as strings).

    Every row must have the header's fields and a value in each ``required`` column.

    Raises:
        RunFileError: the file is missing or unreadable, or a row is short, long or lacks a
            required value (a truncated file).
    """

    def parse(p: Path) -> list[dict[str, str]]:
        with open(p, newline="") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
            header = reader.fieldnames or []
        lacking = [k for k in required if k not in header]
        if lacking:  # an empty file, or one cut inside its header
            raise ValueError(f"the header has no {', '.join(lacking)} column")
        for i, row in enumerate(rows, start=2):
            if None in row or None in row.values():  # more or fewer fields than the header: truncated
                raise ValueError(f"line {i} does not have the header's {len(row) - (None in row)} fields")
            empty = [k for k in required if not row.get(k)]
            if empty:
                raise ValueError(f"line {i} has no {', '.join(empty)}")
        return rows

    return read_run_file(path, parse, what, fix)


def _read_json(path: Path, required: Sequence[str] = ()) -> dict[str, Any]:
    with open(path) as f:
        data = json.load(f)
    _check_mapping(data, required)
    return data


def _check_mapping(data: Any, required: Sequence[str]) -> None:
    if not isinstance(data, dict):
        raise ValueError(f"expected a mapping, found {type(data).__name__}")
    missing = [k for k in required if k not in data]
    if missing:
        raise ValueError(f"no {', '.join(missing)} in it")


def _csv_value(v: Any) -> Any:
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, bool):
        return int(v)
    return v


def _json_default(o: Any) -> Any:
    if hasattr(o, "item"):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


#: Environment keys whose default changed, each with the value that runs written before the change
#: used. ``config.yaml`` of a new run names every one of them (``cli.protocol`` writes them out), and
#: :meth:`RunDir.read_config` fills in the old value where a run's ``config.yaml`` lacks the key, so
#: eval, report, video and resume of an older run use the environment it was trained in. Add a key
#: here in the commit that changes its default in ``town_gym.config.EnvConfig``.
ENV_DEFAULTS_BEFORE: Mapping[str, Any] = MappingProxyType(
    {
        "map": "builtin",  # the hand-built towns, before CARLA's real towns became the default map
        "state_units": "raw",  # the paper's units, before the state vector was scaled to unit range
    }
)

RESUME_LOGS = "resume_"  # logs/resume_<N>/: the logs of the process that resumed from step N
SHIFT_PREFIX = "shift_"  # eval/shift_<label>/: the evaluation under a held-out shift
_CHECKPOINT_PREFIX = "step_"  # checkpoints/step_<N>.zip and its side files step_<N>.<suffix>


def checkpoint_step_of(path: Path) -> int | None:
    """The step N of a checkpoint file or side file ``step_<N>.<suffix>`` (None for another name)."""
    head, dot, _ = Path(path).name.partition(".")
    digits = head[len(_CHECKPOINT_PREFIX) :]
    if not (dot and head.startswith(_CHECKPOINT_PREFIX) and digits.isascii() and digits.isdigit()):
        return None
    return int(digits)


@dataclass(frozen=True)
class RunDir:
    """Paths of one run directory (see the module docstring for the layout).

    Args:
        root: the run directory (a ``str`` is taken as a path).
    """

    root: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root))

    @property
    def config(self) -> Path:  # noqa: D102
        return self.root / "config.yaml"

    @property
    def lock_file(self) -> Path:  # noqa: D102
        return self.root / "run.lock"

    @property
    def status_file(self) -> Path:  # noqa: D102
        return self.root / "status.json"

    @property
    def logs(self) -> Path:  # noqa: D102
        return self.root / "logs"

    @property
    def progress_csv(self) -> Path:
        """``logs/progress.csv``: the first training process's log (all of them: :meth:`progress_logs`)."""
        return self.logs / "progress.csv"

    @property
    def checkpoints(self) -> Path:  # noqa: D102
        return self.root / "checkpoints"

    @property
    def selection_csv(self) -> Path:  # noqa: D102
        return self.root / "selection.csv"

    @property
    def selection_json(self) -> Path:  # noqa: D102
        return self.root / "selection.json"

    @property
    def eval_dir(self) -> Path:  # noqa: D102
        return self.root / "eval"

    @property
    def eval_meta(self) -> Path:
        """``eval/meta.json``: the setting of the clean evaluation (read it with :meth:`read_eval_meta`)."""
        return self.eval_dir / "meta.json"

    def shift_dir(self, label: str) -> Path:
        """``eval/shift_<label>/``: the evaluation under the held-out shift ``label`` (``"weather=fog"``).

        It holds the files of ``eval/`` under the same names (:attr:`episodes_csv`,
        :attr:`aggregates_json`, :attr:`eval_meta`); ``cli.evaluation.shift_label`` makes the label.
        """
        if not label:
            raise ValueError("a held-out shift needs a label; the clean evaluation is eval_dir")
        return self.eval_dir / f"{SHIFT_PREFIX}{label}"

    def shift_dirs(self) -> dict[str, Path]:
        """The folders of the held-out shifts evaluated so far, ``{label: shift_dir(label)}``, sorted."""
        if not self.eval_dir.is_dir():
            return {}
        found = sorted(p for p in self.eval_dir.glob(f"{SHIFT_PREFIX}?*") if p.is_dir())
        return {p.name[len(SHIFT_PREFIX) :]: p for p in found}

    @property
    def videos_dir(self) -> Path:
        """``videos/``: where ``town-gym video`` records (unless given ``--out``)."""
        return self.root / "videos"

    @property
    def replay_dir(self) -> Path:
        """``checkpoints/replay/``: the DreamerV3 replay chunks that the ``.replay.json`` manifests list.

        ``dreamer_plugin.replay`` (which knows no run directory) writes them into ``replay/`` beside
        the manifest it is given (``chunk_dir``); the manifest is :meth:`side_file` of the
        checkpoint, so its ``replay/`` is this one.
        """
        return self.checkpoints / "replay"

    @property
    def episodes_csv(self) -> Path:  # noqa: D102
        return self.eval_dir / "episodes.csv"

    @property
    def aggregates_json(self) -> Path:  # noqa: D102
        return self.eval_dir / "aggregates.json"

    # ---------------------------------------------------------------- replacing a run (--overwrite)

    @property
    def replaced(self) -> Path:
        """``.replaced/``: the run ``train --overwrite`` replaces, kept until the first new checkpoint."""
        return self.root / ".replaced"

    @property
    def _replacing(self) -> Path:
        """``.replacing/``: :attr:`replaced` while files move in or out (a kill then moves them back)."""
        return self.root / ".replacing"

    def own_entries(self) -> list[Path]:
        """The entries of the folder that belong to the run (:data:`RUN_ENTRIES` and temporaries), sorted.

        The lock file and the :attr:`replaced` folder are not among them; neither is any file the
        user put beside the run (notes, other folders).
        """
        if not self.root.is_dir():
            return []
        return sorted(p for p in self.root.iterdir() if p.name in RUN_ENTRIES or is_temporary(p))

    def check_replaceable(self) -> None:
        """Raise when ``train --overwrite`` must not replace this folder's contents.

        An absent or empty folder, or a run directory (``config.yaml``) with no other run inside it,
        may be replaced; a folder that holds files but no run, or that holds other runs, may not.

        Raises:
            ValueError: one line naming the folder, what it holds and what to do.
        """
        if not self.root.exists():
            return
        if not self.root.is_dir():
            raise ValueError(f"--out {self.root} is a file, not a run directory; pick another --out")
        others = [rd.root for rd in find_run_dirs(self.root) if rd.root != self.root]
        if others:
            shown = ", ".join(str(p.relative_to(self.root)) for p in others[:3])
            more = f" and {len(others) - 3} more" if len(others) > 3 else ""
            raise ValueError(
                f"--overwrite refuses {self.root}: it holds other runs ({shown}{more}); "
                "point --out at one run directory"
            )
        if self.config.is_file() or self.replaced.is_dir() or self._replacing.is_dir():
            return
        foreign = [p.name for p in self.root.iterdir() if p not in self.own_entries() and p != self.lock_file]
        if foreign:
            raise ValueError(
                f"--overwrite refuses {self.root}: it is not a run directory (no config.yaml) and holds "
                f"{', '.join(sorted(foreign)[:3])}{' ...' if len(foreign) > 3 else ''}; "
                "pick another --out or empty the folder yourself"
            )

    def remove_own_entries(self) -> None:
        """Delete the run's own files (:meth:`own_entries`); the lock file and the user's files stay."""
        for p in self.own_entries():
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink(missing_ok=True)

    def set_aside(self) -> list[Path]:
        """Move the run's own files into :attr:`replaced` (the files beside the run stay where they are).

        The files move into ``.replacing/``, which is renamed to ``.replaced/`` once all are in, so
        that :meth:`recover_replaced` knows whether the new run has begun writing.

        Returns:
            The entries moved aside.

        Raises:
            ValueError: :meth:`check_replaceable` refuses the folder, or an earlier replacement is
                still pending (call :meth:`recover_replaced` first).
        """
        self.check_replaceable()
        if self.replaced.exists() or self._replacing.exists():
            raise ValueError(f"{self.root} still holds the run an earlier --overwrite replaced; resume it")
        entries = self.own_entries()
        if not entries:
            return []
        self._replacing.mkdir()
        for p in entries:
            os.replace(p, self._replacing / p.name)
        os.replace(self._replacing, self.replaced)
        return entries

    def restore_replaced(self) -> None:
        """Put the run kept in :attr:`replaced` back, removing the replacing run's own files first."""
        if self.replaced.is_dir():
            self.remove_own_entries()  # the new run's: it failed before its first checkpoint
            os.replace(self.replaced, self._replacing)
        if self._replacing.is_dir():
            for p in sorted(self._replacing.iterdir()):
                os.replace(p, self.root / p.name)
            self._replacing.rmdir()

    def discard_replaced(self) -> None:
        """Delete the replaced run (the new run has written its first checkpoint)."""
        if self.replaced.is_dir():
            shutil.rmtree(self.replaced)

    def recover_replaced(self) -> str | None:
        """Finish an ``--overwrite`` that a kill interrupted (call it holding the run lock).

        A new run with a checkpoint keeps its place and the old run is deleted; a new run without
        one is removed and the old run put back.

        Returns:
            What was done (one line), or None when no replacement was pending.
        """
        if not (self.replaced.is_dir() or self._replacing.is_dir()):
            return None
        if not self._replacing.is_dir() and (self.checkpoint_steps() or self.reached("trained")):
            self.discard_replaced()
            return None
        self.restore_replaced()
        return (
            f"{self.root}: an earlier `train --overwrite` stopped before its first checkpoint; "
            "the run it replaced is back in place"
        )

    def checkpoint(self, step: int) -> Path:
        """Path of the checkpoint saved after ``step`` environment steps."""
        return self.side_file(step, ".zip")

    def side_file(self, step: int, suffix: str) -> Path:
        """``checkpoints/step_<N><suffix>``: a file of the checkpoint of ``step`` (``".resume.npz"``)."""
        return self.checkpoints / f"{_CHECKPOINT_PREFIX}{int(step)}{suffix}"

    def read_config(self) -> dict[str, Any]:
        """Load the resolved configuration, with a clear error when this is not a run directory.

        An ``env`` key of :data:`ENV_DEFAULTS_BEFORE` that the file lacks (a run written before
        that key's default changed) comes back with the value the run was trained with.

        Raises:
            FileNotFoundError: there is no ``config.yaml``.
            RunFileError: ``config.yaml`` is unreadable or lacks ``algo`` or ``seed``.
        """
        if not self.config.is_file():
            raise FileNotFoundError(
                f"{self.root} is not a run directory (no config.yaml); create one with `town-gym train`"
            )

        def parse(p: Path) -> dict[str, Any]:
            with open(p) as f:
                data = yaml.safe_load(f)
            _check_mapping(data, ("algo", "seed"))
            if not isinstance(data["algo"], str):
                raise ValueError(f"algo must be an algorithm name, got {data['algo']!r}")
            if isinstance(data["seed"], bool) or not isinstance(data["seed"], int):
                raise ValueError(f"seed must be an integer, got {data['seed']!r}")
            if isinstance(data.get("env"), dict):
                data["env"] = {**ENV_DEFAULTS_BEFORE, **data["env"]}
            return data

        return read_run_file(
            self.config, parse, "run config", "restore it or start afresh with `town-gym train --overwrite`"
        )

    def status(self) -> str:
        """The lifecycle stage reached ("missing" when there is no status file)."""
        if not self.status_file.is_file():
            return "missing"

        def parse(p: Path) -> str:
            status = _read_json(p, ("status",))["status"]
            if status not in STATUS_ORDER:
                raise ValueError(f"unknown status {status!r}")
            return status

        return read_run_file(
            self.status_file,
            parse,
            "status record",
            "delete it; `town-gym train --resume` and `town-gym eval` write it again",
        )

    def set_status(self, status: str, **extra: Any) -> None:
        """Record the lifecycle stage ``status`` (one of :data:`STATUS_ORDER`)."""
        if status not in STATUS_ORDER:
            raise ValueError(f"unknown status {status!r}; valid: {', '.join(STATUS_ORDER)}")
        atomic_write_json(self.status_file, {"status": status, **extra})

    def reached(self, status: str) -> bool:
        """Whether the run has reached ``status`` or a later stage."""
        cur = self.status()
        return cur in STATUS_ORDER and STATUS_ORDER.index(cur) >= STATUS_ORDER.index(status)

    def read_selection(self) -> dict[str, Any]:
        """The selected checkpoint record written by the training protocol."""
        if not self.selection_json.is_file():
            raise FileNotFoundError(
                f"{self.root} has no selection.json: training did not finish; "
                "resume it with `town-gym train --resume` or `town-gym sweep`"
            )

        def parse(p: Path) -> dict[str, Any]:
            data = _read_json(p, ("selected_step", "checkpoint"))
            step, ckpt = data["selected_step"], data["checkpoint"]
            if isinstance(step, bool) or not isinstance(step, int) or step < 0:
                raise ValueError(f"selected_step must be a step count, got {step!r}")
            if not isinstance(ckpt, str):
                raise ValueError(f"checkpoint must be a path inside the run, got {ckpt!r}")
            self.inside(ckpt, "checkpoint")
            return data

        return read_run_file(
            self.selection_json,
            parse,
            "selection record",
            "delete it and rerun `town-gym train --resume` to select again",
        )

    def inside(self, relative: str, key: str) -> Path:
        """``root / relative``, which must lie inside the run (a path read from one of its files).

        Raises:
            ValueError: the path leaves the run directory (absolute, ``..``, or a link out of it).
        """
        path = self.root / relative
        if not path.resolve().is_relative_to(self.root.resolve()):
            raise ValueError(f"{key} {relative!r} lies outside the run directory")
        return path

    def selected_checkpoint(self) -> tuple[Path, int]:
        """The selected checkpoint's path (inside the run, checked) and step, from ``selection.json``."""
        sel = self.read_selection()
        return self.root / sel["checkpoint"], int(sel["selected_step"])

    def read_aggregates(self, folder: Path | None = None) -> dict[str, Any]:
        """The per-town evaluation aggregates of this run (``folder``: another evaluation's than eval/)."""
        path = self.aggregates_json if folder is None else Path(folder) / self.aggregates_json.name
        if not path.is_file():
            shown = path.relative_to(self.root) if path.is_relative_to(self.root) else path
            raise FileNotFoundError(f"{self.root} has no {shown}: run `town-gym eval {self.root}`")

        def parse(p: Path) -> dict[str, Any]:
            data = _read_json(p)
            for town, agg in data.items():
                _check_mapping(agg, ("episodes", "success_pct"))
                for k, v in agg.items():
                    if isinstance(v, bool) or not isinstance(v, (int, float)):
                        raise ValueError(f"{town}.{k} must be a number, got {v!r}")
            return data

        return read_run_file(path, parse, "evaluation aggregates", f"rerun `town-gym eval {self.root}`")

    def read_episodes(self, folder: Path | None = None) -> list[dict[str, str]]:
        """The per-episode evaluation records (``eval/episodes.csv``, or those of ``folder``)."""
        return read_csv(
            self.episodes_csv if folder is None else Path(folder) / self.episodes_csv.name,
            "episode records",
            f"rerun `town-gym eval {self.root}`",
            required=("town", "route", "success", "termination"),
        )

    def read_eval_meta(self, folder: Path | None = None, missing_ok: bool = False) -> dict[str, Any] | None:
        """The record of an evaluation's setting: :attr:`eval_meta`, or that of ``folder`` (a shift's).

        Args:
            folder: the evaluation's folder (default ``eval/``; :meth:`shift_dir` for a shift).
            missing_ok: return None when there is no record (a run evaluated before it was kept).

        Raises:
            RunFileError: the record is unreadable or not a mapping, or missing (unless ``missing_ok``).
        """
        path = self.eval_meta if folder is None else Path(folder) / self.eval_meta.name
        if missing_ok and not path.is_file():
            return None
        return read_run_file(path, _read_json, "evaluation record", f"rerun `town-gym eval {self.root}`")

    def read_selection_rows(self) -> list[dict[str, str]]:
        """The validation rows of ``selection.csv`` (one per checkpoint, oldest first)."""
        return read_csv(
            self.selection_csv,
            "validation log",
            "delete it and the checkpoints, then rerun `town-gym train --resume`",
            required=("step", "success_pct", "collisions_per_km"),
        )

    def remove_checkpoint(self, step: int) -> None:
        """Delete the checkpoint of ``step`` and its side files (``step_<N>.*``), the checkpoint first.

        Removing ``step_<N>.zip`` first means a crash in between leaves side files without a
        checkpoint (ignored), never a checkpoint without its side files.
        """
        self.checkpoint(step).unlink(missing_ok=True)
        for p in self.checkpoints.glob(self.side_file(step, ".*").name):
            p.unlink(missing_ok=True)

    def remove_temporaries(self) -> list[Path]:
        """Delete the temporaries (``.<name>.<random>.tmp``) that a killed process left; returns them.

        Only call this while no other process writes into the run directory.
        """
        found = sorted(p for p in self.root.rglob(".*.tmp") if is_temporary(p))
        for p in found:
            if p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)
        return found

    def resume_logs(self, start: int) -> Path:
        """The log folder of the process that resumed the run from step ``start``."""
        return self.logs / f"{RESUME_LOGS}{start}"

    def progress_logs(self) -> list[Path]:
        """The run's SB3 ``progress.csv`` files in training order (only the files that exist).

        ``logs/progress.csv`` of the first process, then the one in :meth:`resume_logs` of each
        resume, by step: pass the list to
        :func:`dreamer_plugin.auxiliary.diagnostics.read_progress` to read them as one log.
        """
        first = self.progress_csv
        return ([first] if first.is_file() else []) + [p for _, p in self.resumed_progress_logs()]

    def resumed_progress_logs(self) -> list[tuple[int, Path]]:
        """``(start step, progress.csv)`` of each resumed process that wrote one, by step."""
        resumed = []
        for p in self.logs.glob(f"{RESUME_LOGS}*/{self.progress_csv.name}"):
            try:
                resumed.append((int(p.parent.name[len(RESUME_LOGS) :]), p))
            except ValueError:
                continue
        return sorted(resumed)

    def checkpoint_steps(self) -> list[int]:
        """Steps of the saved ``step_<N>.zip`` checkpoints, ascending."""
        if not self.checkpoints.is_dir():
            return []
        steps = (checkpoint_step_of(p) for p in self.checkpoints.glob(f"{_CHECKPOINT_PREFIX}*.zip"))
        return sorted({s for s in steps if s is not None and self.checkpoint(s).is_file()})


_ANY = RunDir(Path("RUN_DIR"))
#: The entries of a run directory that belong to the run: what ``train --overwrite`` replaces.
RUN_ENTRIES = frozenset(
    p.name
    for p in (
        _ANY.config,
        _ANY.status_file,
        _ANY.logs,
        _ANY.checkpoints,
        _ANY.selection_csv,
        _ANY.selection_json,
        _ANY.eval_dir,
        _ANY.videos_dir,
    )
)


def find_run_dirs(root: Path) -> list[RunDir]:
    """All run directories (folders holding ``config.yaml``) at or below ``root``, sorted.

    Hidden folders below ``root`` (a run that ``--overwrite`` keeps aside in ``.replaced/``) are
    not searched.
    """
    root = Path(root)
    found = {
        p.parent
        for p in root.rglob(_ANY.config.name)
        if not any(part.startswith(".") for part in p.relative_to(root).parts[:-1])
    }
    return [RunDir(p) for p in sorted(found)]
