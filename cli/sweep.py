"""``town-gym sweep``: train and evaluate every (algorithm, seed) run, locally or on a Ray cluster.

A run is ``OUT/ALGO/seed_N`` and is driven the same way by both backends: ``train`` then ``eval``
as child processes (``python -m cli.main ...``) with their output appended to
``OUT/sweep_logs/ALGO_seed_N.log``. What a run still needs is decided from its files when it
starts: an evaluated run is skipped, a trained one only evaluated, a configured or broken one
resumed from its latest checkpoint (``train --resume``), a missing one trained from scratch.

Backends:

- ``local`` (default): ``--jobs`` runs at a time on this machine. Each child runs in its own
  session (process group), so a terminal's Ctrl-C reaches only the sweep, which then stops every
  child group (SIGTERM, SIGKILL after :data:`STOP_GRACE_S`); SIGTERM of the sweep does the same.
  On Linux each child also asks the kernel for SIGKILL when its parent dies
  (``prctl(PR_SET_PDEATHSIG)``, set by a small exec wrapper, :func:`exec_with_parent`), so even
  ``kill -9`` of the sweep stops the ``train``/``eval`` processes. What SIGKILL cannot stop is
  anything those children start themselves (nothing today) and, off Linux, the children: they
  then finish their run on their own, and the run-directory lock (:mod:`cli.runlock`) keeps that
  harmless: a re-run sweep's ``train`` on the same run fails at once naming the orphan's pid,
  instead of writing the same checkpoints beside it.
- ``ray``: every run is one Ray task (``ray.remote`` with ``num_cpus``/``num_gpus`` per run,
  fractional GPUs allowed) on an existing cluster. The task runs the same two commands on the
  node Ray picks, so run directories must be on storage every node mounts at the same path. A
  task whose worker or node dies is retried by Ray (``max_retries``; a child killed by a signal,
  such as the OOM killer, raises :class:`RunInterrupted`, which is retried too) and the retry
  resumes from the run's latest checkpoint. Ray tasks rather than Ray Tune: each run is an
  independent protocol run with its own checkpoint selection, not a trial of a search; tasks give
  the resource declaration, placement and retry we need and nothing that would duplicate the run
  directory (Tune's trial folders, experiment state and ``tune.report`` inside the training loop).

Progress: both backends keep a table of runs (state, env steps, last validation success, ETA,
the host and pid writing the run) read from the run directories' own files (``status.json``,
``selection.csv``, ``logs/**/progress.csv``, ``run.lock``), so it is right whichever node trains
a run. It is redrawn in place on a terminal, printed as one line per change otherwise, and
written atomically to ``OUT/sweep_status.json``, which ``town-gym sweep --status OUT`` prints.
"""

from __future__ import annotations

import contextlib
import csv
import ctypes
import io
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from cli import runlock
from cli.checks import comma_list
from cli.rundir import STATUS_ORDER, RunDir, atomic_write_json

#: Seconds a stopped child gets between SIGTERM and SIGKILL of its process group.
STOP_GRACE_S = 10.0
#: Name of the status table a running sweep keeps in its output folder.
STATUS_FILE = "sweep_status.json"
#: How a child is started on Linux: ``python -m cli.sweep --exec-with-parent PID -- CMD...``.
EXEC_FLAG = "--exec-with-parent"
_PR_SET_PDEATHSIG = 1  # linux/prctl.h
#: What reading a run file that is missing, cut short or corrupt raises; the table shows "-" for it.
_UNREADABLE = (OSError, ValueError, KeyError, TypeError)


class SweepError(RuntimeError):
    """A sweep cannot start (Ray missing, no cluster at the address); the message says what to do."""


class SweepInterrupted(RuntimeError):
    """SIGINT or SIGTERM stopped the sweep; ``signum`` is the signal and ``stopped`` the runs cut short."""

    def __init__(self, signum: int, stopped: int):
        super().__init__(
            f"sweep stopped by {_signal_name(signum)}: {stopped} running run(s) stopped; "
            "rerun the same command to resume them from their last checkpoints"
        )
        self.signum, self.stopped = signum, stopped


class RunInterrupted(RuntimeError):
    """A run's child process was killed by a signal (OOM killer, preemption): worth a retry."""


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs: the grid and the options every run gets.

    Attributes:
        algos: algorithm names.
        seeds: training seeds.
        out: output folder (absolute: Ray workers do not share the driver's working directory).
        budget: run budget(s) of new runs (``"cpu,debug"``: merged left to right).
        steps: environment steps of new runs (``None``: the budget's).
        sets: ``--set KEY=VALUE`` overrides of new runs.
        device: torch device of ``train`` and ``eval``.
        towns: held-out towns to evaluate (empty: all).
        episodes: evaluation episodes per town.
    """

    algos: tuple[str, ...]
    seeds: tuple[int, ...]
    out: Path
    budget: str = "paper"
    steps: int | None = None
    sets: tuple[str, ...] = ()
    device: str = "auto"
    towns: tuple[str, ...] = ()
    episodes: int = 60

    def runs(self) -> list[tuple[str, int]]:
        """Every (algorithm, seed), algorithms outermost."""
        return [(a, s) for a in self.algos for s in self.seeds]

    def run_dir(self, algo: str, seed: int) -> RunDir:
        """``OUT/ALGO/seed_N``."""
        return RunDir(self.out / algo / f"seed_{seed}")

    def log_path(self, algo: str, seed: int) -> Path:
        """``OUT/sweep_logs/ALGO_seed_N.log`` (appended to by every attempt)."""
        return self.out / "sweep_logs" / f"{algo}_seed_{seed}.log"


@dataclass(frozen=True)
class RunResult:
    """How one run of a sweep ended.

    Attributes:
        algo: algorithm name.
        seed: training seed.
        ok: whether the run is evaluated now.
        message: one line, ``"ppo seed 2: trained and evaluated"``.
        signal: the signal that killed the failing child (0: none).
    """

    algo: str
    seed: int
    ok: bool
    message: str
    signal: int = 0


def commands(spec: SweepSpec, algo: str, seed: int) -> list[list[str]]:
    """The ``train``/``eval`` command lines run ``(algo, seed)`` still needs (empty: evaluated)."""
    rd = spec.run_dir(algo, seed)
    if rd.reached("evaluated"):
        return []
    py = [sys.executable, "-m", "cli.main"]
    cmds = []
    if not rd.reached("trained"):
        cmd = [*py, "train", "--algo", algo, "--seed", str(seed), "--out", str(rd.root), "--no-progress"]
        if rd.config.is_file():
            cmd.append("--resume")
        else:
            cmd += ["--budget", spec.budget, "--device", spec.device]
            cmd += ["--steps", str(spec.steps)] if spec.steps else []
            for s in spec.sets:
                cmd += ["--set", s]
        cmds.append(cmd)
    ev = [*py, "eval", str(rd.root), "--episodes", str(spec.episodes), "--no-progress"]
    ev += ["--device", spec.device] + (["--towns", ",".join(spec.towns)] if spec.towns else [])
    cmds.append(ev)
    return cmds


def _done_message(cmds: Sequence[Sequence[str]]) -> str:
    if not cmds:
        return "done, skipped"
    if len(cmds) == 2:
        return "resumed and evaluated" if "--resume" in cmds[0] else "trained and evaluated"
    return "evaluated"


def child_argv(cmd: Sequence[str]) -> list[str]:
    """``cmd`` behind the PDEATHSIG exec wrapper on Linux (unchanged elsewhere)."""
    if not sys.platform.startswith("linux"):
        return list(cmd)
    return [sys.executable, "-m", "cli.sweep", EXEC_FLAG, str(os.getpid()), "--", *cmd]


def exec_with_parent(parent_pid: int, cmd: Sequence[str]) -> None:
    """Ask for SIGKILL when the parent dies (``PR_SET_PDEATHSIG``), then ``exec`` ``cmd``.

    The setting survives ``execve``. It is tied to the parent *thread* that started the child:
    both backends start children from their main thread. If the parent died before the setting
    took effect, the child has been re-parented already and exits instead of running unwatched.
    """
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
        err = ctypes.get_errno()
        print(f"prctl(PR_SET_PDEATHSIG) failed: {os.strerror(err)}; the child may outlive its parent")
    if os.getppid() != parent_pid:
        sys.exit(f"parent {parent_pid} exited before {cmd[0]} started; not starting it")
    os.execv(cmd[0], list(cmd))


class RunProcess:
    """One run's remaining commands, executed one after another as child processes.

    Each child runs in its own session (process group) behind :func:`child_argv`, with output
    appended to the run's sweep log. Call :meth:`poll` until it returns the result; :meth:`stop`
    ends the current child's process group.

    Args:
        spec: the sweep.
        algo: algorithm name.
        seed: training seed.
    """

    def __init__(self, spec: SweepSpec, algo: str, seed: int):
        self.spec, self.algo, self.seed = spec, algo, seed
        self.cmds = commands(spec, algo, seed)
        self.log = spec.log_path(algo, seed)
        self._todo = list(self.cmds)
        self._proc: subprocess.Popen | None = None
        self._logf: io.TextIOBase | None = None

    def poll(self) -> RunResult | None:
        """Start the next command when the current one finished; the result once all are done."""
        if self._proc is not None:
            rc = self._proc.poll()
            if rc is None:
                return None
            cmd = self._proc.args
            self._end_child()
            if rc != 0:
                self._todo.clear()
                what = cmd[cmd.index("cli.main") + 1] if "cli.main" in cmd else "command"
                how = f"killed by {_signal_name(-rc)}" if rc < 0 else f"exit code {rc}"
                return RunResult(
                    self.algo,
                    self.seed,
                    False,
                    f"{self._name()}: FAILED ({what}, {how}), see {self.log}",
                    signal=-rc if rc < 0 else 0,
                )
        if not self._todo:
            return RunResult(self.algo, self.seed, True, f"{self._name()}: {_done_message(self.cmds)}")
        cmd = self._todo.pop(0)
        self.log.parent.mkdir(parents=True, exist_ok=True)
        self._logf = open(self.log, "a")
        self._logf.write(
            f"$ {' '.join(cmd)}  # {socket.gethostname()} {time.strftime('%Y-%m-%dT%H:%M:%S')}\n"
        )
        self._logf.flush()
        self._proc = subprocess.Popen(
            child_argv(cmd),
            stdin=subprocess.DEVNULL,
            stdout=self._logf,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        return None

    def stop(self, grace: float = STOP_GRACE_S) -> None:
        """SIGTERM the current child's process group, SIGKILL it after ``grace`` seconds."""
        stop_all([self], grace)

    def _terminate(self) -> None:
        if self._proc is not None:
            _signal_group(self._proc.pid, signal.SIGTERM)

    def _reap(self, deadline: float) -> None:
        """Wait for the child until ``deadline`` (monotonic), then SIGKILL its group."""
        if self._proc is None:
            return
        try:
            self._proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            _signal_group(self._proc.pid, signal.SIGKILL)
            self._proc.wait()
        _signal_group(self._proc.pid, signal.SIGKILL)  # anything the child left in its group
        self._end_child()
        self._todo.clear()

    def _end_child(self) -> None:
        if self._logf is not None:
            self._logf.close()
        self._proc, self._logf = None, None

    def _name(self) -> str:
        return f"{self.algo} seed {self.seed}"


def stop_all(procs: Sequence[RunProcess], grace: float = STOP_GRACE_S) -> None:
    """SIGTERM every child's process group at once, then SIGKILL what is left after ``grace`` seconds."""
    for p in procs:
        p._terminate()
    deadline = time.monotonic() + grace
    for p in procs:
        p._reap(deadline)


def _signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def _signal_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def run_to_end(spec: SweepSpec, algo: str, seed: int, poll_s: float = 1.0) -> RunResult:
    """Run ``(algo, seed)`` to its end in the calling process's children (the Ray task body).

    Raises:
        RunInterrupted: a child was killed by a signal (a retry resumes from the last checkpoint).
    """
    proc = RunProcess(spec, algo, seed)
    try:
        while (res := proc.poll()) is None:
            time.sleep(poll_s)
    except BaseException:  # KeyboardInterrupt from ray.cancel, SystemExit: stop the child, then re-raise
        proc.stop()
        raise
    if res.signal:
        raise RunInterrupted(res.message)
    return res


# --------------------------------------------------------------------------------------------
# progress from the run directories' files


def _progress_rows(path: Path) -> tuple[dict[str, str] | None, dict[str, str] | None]:
    """First and last rows of an SB3 ``progress.csv`` that carry ``time/total_timesteps``.

    Reads the header, the start and the last 64 KiB only: the file grows for the whole run.
    """
    key, chunk = "time/total_timesteps", 1 << 16
    with open(path, "rb") as f:
        header = next(csv.reader([f.readline().decode()]), [])
        head = f.read(chunk).decode(errors="replace").split("\n")[:-1]  # the last piece may be cut
        f.seek(max(0, f.seek(0, os.SEEK_END) - chunk))
        tail = f.read().decode(errors="replace").split("\n")[1:-1]  # so may the first and the last
    if key not in header:
        return None, None
    rows = [dict(zip(header, r, strict=False)) for r in csv.reader([*head, *tail])]
    rows = [r for r in rows if len(r) == len(header) and r.get(key)]
    return (rows[0], rows[-1]) if rows else (None, None)


def run_progress(rd: RunDir) -> dict[str, Any]:
    """A run's progress from its own files (any node may be writing them).

    Returns:
        ``stage`` (status.json, "missing" before config), ``steps`` (environment steps done),
        ``budget`` (config steps), ``val_step`` and ``val_success_pct`` (last validation),
        ``steps_per_s`` (training rate of the current process), ``eta_s`` (training time left)
        and ``holder`` (``host:pid`` in the lock file, empty when no process holds it).
    """
    p: dict[str, Any] = dict.fromkeys(
        ("steps", "budget", "val_step", "val_success_pct", "steps_per_s", "eta_s")
    )
    try:
        p["stage"] = rd.status()
        status = json.loads(rd.status_file.read_text()) if rd.status_file.is_file() else {}
    except _UNREADABLE:
        p["stage"], status = "unreadable", {}
    try:
        p["budget"] = int(yaml.safe_load(rd.config.read_text())["steps"]) if rd.config.is_file() else None
    except (*_UNREADABLE, yaml.YAMLError):
        pass
    steps = [int(status["steps"])] if isinstance(status.get("steps"), int) else []
    try:
        if rd.selection_csv.is_file():
            with open(rd.selection_csv, newline="") as f:
                rows = list(csv.DictReader(f))
            if rows:
                p["val_step"], p["val_success_pct"] = int(rows[-1]["step"]), float(rows[-1]["success_pct"])
                steps.append(p["val_step"])
        logs = rd.progress_logs()  # the newest process's log
        first, last = _progress_rows(logs[-1]) if logs else (None, None)
        if last:
            steps.append(int(float(last["time/total_timesteps"])))
            dt = float(last.get("time/time_elapsed") or 0) - float(first.get("time/time_elapsed") or 0)
            ds = float(last["time/total_timesteps"]) - float(first["time/total_timesteps"])
            rate = ds / dt if dt > 0 and ds > 0 else float(last.get("time/fps") or 0)
            p["steps_per_s"] = rate if rate > 0 else None
    except (*_UNREADABLE, csv.Error):
        pass  # a file being replaced or cut short: the next refresh reads it again
    p["steps"] = max(steps) if steps else None
    if p["stage"] == "training" and p["steps_per_s"] and p["budget"] is not None and p["steps"] is not None:
        p["eta_s"] = max(0.0, (p["budget"] - p["steps"]) / p["steps_per_s"])
    holder = runlock.read_holder(rd.lock_file)
    p["holder"] = "" if holder is None or holder.is_local_and_dead() else f"{holder.host}:{holder.pid}"
    return p


# --------------------------------------------------------------------------------------------
# the status table


@dataclass
class _Row:
    algo: str
    seed: int
    state: str = "queued"  # the sweep's view: queued, running, done, failed, stopped
    message: str = ""
    progress: dict[str, Any] = field(default_factory=dict)


def _shown_state(row: _Row) -> str:
    if row.state != "running":
        return row.state
    stage = row.progress.get("stage", "missing")
    trained = stage in STATUS_ORDER and STATUS_ORDER.index(stage) >= STATUS_ORDER.index("trained")
    return "evaluating" if trained else "training"


def _fmt_eta(s: float | None) -> str:
    if s is None:
        return "-"
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


def format_table(status: dict[str, Any]) -> str:
    """The status table of a ``sweep_status.json`` document, as fixed-width text."""
    head = ("run", "state", "env steps", "last val success", "ETA", "where")
    lines = []
    for r in status["runs"]:
        steps = "-" if r["steps"] is None else f"{r['steps']:,}"
        if r["budget"] is not None:
            steps += f"/{r['budget']:,}"
        val = "-" if r["val_step"] is None else f"{r['val_success_pct']:.1f}% @ {r['val_step']:,}"
        lines.append(
            (f"{r['algo']} seed {r['seed']}", r["state"], steps, val, _fmt_eta(r["eta_s"]), r["where"])
        )
    widths = [max(len(x[i]) for x in [head, *lines]) for i in range(len(head))]
    counts: dict[str, int] = {}
    for r in status["runs"]:
        counts[r["state"]] = counts.get(r["state"], 0) + 1
    summary = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    out = [
        f"sweep {status['out']} ({status['backend']}, {summary}), updated {status['updated']}",
        "  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)).rstrip(),
    ]
    out += ["  ".join(c.ljust(w) for c, w in zip(x, widths, strict=True)).rstrip() for x in lines]
    return "\n".join(out)


class StatusBoard:
    """The live table of a sweep: rows updated by the backend, progress read from the run files.

    Args:
        spec: the sweep.
        backend: "local" or "ray" (shown in the table).
        refresh_s: seconds between reads of the run files (and rewrites of the status file).
        echo: line printer for the non-terminal output.
        live: redraw the table in place (a terminal) instead of printing one line per change.
    """

    def __init__(
        self,
        spec: SweepSpec,
        backend: str,
        refresh_s: float = 5.0,
        echo: Callable[[str], None] = print,
        live: bool = False,
    ):
        self.spec, self.backend, self.refresh_s, self.echo = spec, backend, refresh_s, echo
        self.rows = {(a, s): _Row(a, s) for a, s in spec.runs()}
        self.started = time.strftime("%Y-%m-%dT%H:%M:%S")
        self._last_read = -float("inf")
        self._said: dict[tuple[str, int], tuple] = {}
        self._want_live, self._live = live, None

    def set(self, algo: str, seed: int, state: str, message: str = "") -> None:
        """Record the sweep's view of a run (queued, running, done, failed, stopped)."""
        row = self.rows[(algo, seed)]
        row.state, row.message = state, message or row.message

    def tick(self, force: bool = False) -> None:
        """Every ``refresh_s`` (or now with ``force``): read the run files, write the status file, show."""
        now = time.monotonic()
        if not force and now - self._last_read < self.refresh_s:
            return
        self._last_read = now
        for row in self.rows.values():
            if row.state in ("done", "failed") and row.progress:
                continue  # finished: its files no longer change
            row.progress = run_progress(self.spec.run_dir(row.algo, row.seed))
            if row.state == "queued" and self.backend == "ray" and row.progress["holder"]:
                row.state = "running"  # a Ray task took the run's lock
        doc = self.document()
        atomic_write_json(self.spec.out / STATUS_FILE, doc)
        if self._want_live:
            from rich.live import Live
            from rich.text import Text

            if self._live is None:
                self._live = Live(auto_refresh=False)  # no refresh thread: children are forked from here
                self._live.start()
            self._live.update(Text(format_table(doc)), refresh=True)
        else:
            self._print_changes(doc)

    def document(self) -> dict[str, Any]:
        """The ``sweep_status.json`` content."""
        runs = []
        for row in self.rows.values():
            rd = self.spec.run_dir(row.algo, row.seed)
            p = row.progress
            runs.append(
                {
                    "algo": row.algo,
                    "seed": row.seed,
                    "state": _shown_state(row),
                    "stage": p.get("stage", "missing"),
                    "steps": p.get("steps"),
                    "budget": p.get("budget"),
                    "val_step": p.get("val_step"),
                    "val_success_pct": p.get("val_success_pct"),
                    "steps_per_s": p.get("steps_per_s"),
                    "eta_s": p.get("eta_s") if row.state == "running" else None,
                    "where": p.get("holder", "") if row.state == "running" else "",
                    "run_dir": str(rd.root),
                    "log": str(self.spec.log_path(row.algo, row.seed)),
                    "message": row.message,
                }
            )
        return {
            "backend": self.backend,
            "out": str(self.spec.out),
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "command": runlock.this_command(),
            "started": self.started,
            "updated": time.strftime("%Y-%m-%dT%H:%M:%S"),
            "updated_unix": time.time(),
            "finished": all(r.state in ("done", "failed", "stopped") for r in self.rows.values()),
            "runs": runs,
        }

    def _print_changes(self, doc: dict[str, Any]) -> None:
        for r in doc["runs"]:
            key = (r["algo"], r["seed"])
            said = (r["state"], r["val_step"])
            if self._said.get(key) == said or r["state"] == "queued":
                continue
            self._said[key] = said
            parts = [f"[sweep {time.strftime('%H:%M:%S')}] {r['algo']} seed {r['seed']}: {r['state']}"]
            if r["steps"] is not None:
                parts.append(
                    f"step {r['steps']:,}" + (f"/{r['budget']:,}" if r["budget"] is not None else "")
                )
            if r["val_step"] is not None:
                parts.append(f"last validation {r['val_success_pct']:.1f}% success at step {r['val_step']:,}")
            if r["eta_s"] is not None:
                parts.append(f"ETA {_fmt_eta(r['eta_s'])}")
            if r["where"]:
                parts.append(f"on {r['where']}")
            detail = r["message"].removeprefix(f"{r['algo']} seed {r['seed']}: ")
            if r["state"] in ("failed", "stopped") and detail and detail != r["state"]:
                parts.append(detail)
            self.echo(", ".join(parts))

    def close(self) -> None:
        """Write the final table and stop redrawing."""
        self.tick(force=True)
        if self._live is not None:
            self._live.stop()
            self._live = None


def read_status(out: Path) -> dict[str, Any]:
    """The ``sweep_status.json`` of a sweep folder.

    Raises:
        FileNotFoundError: no sweep has written one there.
    """
    path = Path(out) / STATUS_FILE
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} does not exist: no sweep has run in {out}; start one with `town-gym sweep --out {out}`"
        )
    try:
        return json.loads(path.read_text())
    except ValueError as e:
        raise ValueError(f"{path} is not valid JSON ({e}); it is rewritten by the running sweep") from e


def describe_status(status: dict[str, Any]) -> str:
    """``format_table`` plus where the sweep runs and whether it still does."""
    holder = runlock.Holder(int(status["pid"]), status["host"], status["command"], status["started"])
    age = time.time() - float(status.get("updated_unix", time.time()))
    if status.get("finished"):
        note = "finished"
    elif holder.is_local_and_dead():
        note = "its process has exited: rerun the same command to resume"
    else:
        note = f"running, last update {age:.0f} s ago"
    return f"{format_table(status)}\nsweep {holder.describe()}: {note}"


# --------------------------------------------------------------------------------------------
# backends


class _StopSignals:
    """SIGINT/SIGTERM handlers that only record the signal (the sweep loop acts on it)."""

    def __init__(self) -> None:
        self.signum = 0
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _StopSignals:
        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        if not self.signum:  # answered at once: stopping the runs may take a while
            print(
                f"sweep: {_signal_name(signum)} received, stopping the running runs ...",
                file=sys.stderr,
                flush=True,
            )
        self.signum = signum

    def __exit__(self, *exc) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)


def _skip_done(spec: SweepSpec, board: StatusBoard) -> tuple[list[tuple[str, int]], list[RunResult]]:
    """Split the grid into runs to start and results of runs that need nothing (or cannot be read)."""
    todo, results = [], []
    for a, s in spec.runs():
        rd = spec.run_dir(a, s)
        try:
            done = rd.reached("evaluated")
        except _UNREADABLE as e:
            why = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            results.append(
                RunResult(a, s, False, f"{a} seed {s}: FAILED, {rd.status_file} unreadable ({why})")
            )
            board.set(a, s, "failed", results[-1].message)
            continue
        if done:
            results.append(RunResult(a, s, True, f"{a} seed {s}: {_done_message([])}"))
            board.set(a, s, "done", results[-1].message)
        else:
            todo.append((a, s))
    return todo, results


def run_local(spec: SweepSpec, jobs: int, board: StatusBoard, poll_s: float = 0.2) -> list[RunResult]:
    """Run the sweep on this machine, ``jobs`` runs at a time.

    Raises:
        SweepInterrupted: SIGINT or SIGTERM arrived; every running child was stopped first.
    """
    todo, results = _skip_done(spec, board)
    active: list[RunProcess] = []
    with _StopSignals() as stop:
        try:
            while (todo or active) and not stop.signum:
                while todo and len(active) < jobs:
                    a, s = todo.pop(0)
                    active.append(RunProcess(spec, a, s))
                    board.set(a, s, "running")
                for proc in list(active):
                    res = proc.poll()
                    if res is not None:
                        active.remove(proc)
                        results.append(res)
                        board.set(res.algo, res.seed, "done" if res.ok else "failed", res.message)
                board.tick(force=False)
                time.sleep(poll_s)
        finally:
            stop_all(active)  # interrupted (or an error in the loop): no child outlives the sweep
            for proc in active:
                board.set(proc.algo, proc.seed, "stopped", f"{proc.algo} seed {proc.seed}: stopped")
            board.close()
    if stop.signum:
        raise SweepInterrupted(stop.signum, len(active))
    return results


def _ray_task(spec: SweepSpec, algo: str, seed: int) -> RunResult:
    """The body of one run's Ray task (a module-level function, so workers import it by name)."""
    return run_to_end(spec, algo, seed)


def import_ray():
    """Import Ray, or fail with the install hint."""
    try:
        import ray
    except ImportError as e:
        raise SweepError(
            "the ray backend needs Ray: pip install 'town-gym[ray]' (or pip install 'ray>=2.9') "
            "on every node of the cluster"
        ) from e
    return ray


@contextlib.contextmanager
def ray_connection(address: str):
    """Connect to the Ray cluster at ``address`` for the ``with`` block; yields the ``ray`` module.

    ``address`` is "auto" (the cluster this node belongs to), "HOST:PORT", "ray://HOST:10001" (Ray
    client) or "local" (a private single-machine Ray). An already initialised Ray (a test's local
    cluster) is used as it is and left connected.

    Raises:
        SweepError: Ray is not installed or no cluster answers at ``address``.
    """
    ray = import_ray()
    if ray.is_initialized():
        yield ray
        return
    if address != "local":
        check_reachable(address)
    try:
        ray.init(address=address, log_to_driver=False)
    except KeyboardInterrupt:
        raise SweepInterrupted(signal.SIGINT, 0) from None
    except Exception as e:  # noqa: BLE001 - Ray raises many kinds (auth, version, timeout): one line each
        why = str(e).strip().splitlines()[0] if str(e).strip() else repr(e)
        raise SweepError(
            f"cannot connect to a Ray cluster at {address!r} ({why}); start one with `ray start --head` "
            "or pass --address HOST:PORT (docs/cli.md, 'Running on a cluster')"
        ) from e
    try:
        yield ray
    finally:
        ray.shutdown()


#: Seconds the sweep waits for a TCP connection to the cluster's address before it gives up.
CONNECT_TIMEOUT_S = 10.0


def check_reachable(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Fail at once when nothing listens at the cluster address (Ray itself retries for minutes).

    ``auto`` is looked up as Ray does (``RAY_ADDRESS``, else the cluster started on this node);
    ``ray://HOST:PORT`` and ``HOST:PORT`` are tried with one TCP connection.

    Raises:
        SweepError: no cluster at ``address``.
    """
    target = address
    if address == "auto":
        target = os.environ.get("RAY_ADDRESS", "")
        if not target:
            try:
                from ray._private.services import find_bootstrap_address

                target = find_bootstrap_address(None) or ""
            except (ImportError, ConnectionError, RuntimeError, ValueError):
                target = ""
        if not target:
            raise SweepError(
                "no Ray cluster runs on this node (--address auto); start one with `ray start --head` "
                "or pass --address HOST:PORT (docs/cli.md, 'Running on a cluster')"
            )
    hostport = target.removeprefix("ray://")
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit():
        raise SweepError(f"--address {address!r} is not auto, local, HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as e:
        raise SweepError(
            f"no Ray cluster answers at {target} ({e.strerror or type(e).__name__}); check the address "
            "(`ray status` on the head node) or start one with `ray start --head` "
            "(docs/cli.md, 'Running on a cluster')"
        ) from e


def run_ray(
    spec: SweepSpec,
    board: StatusBoard,
    ray: Any,
    gpus_per_run: float = 0.0,
    cpus_per_run: float = 1.0,
    max_retries: int = 3,
    echo: Callable[[str], None] = print,
    poll_s: float = 0.5,
) -> list[RunResult]:
    """Run every (algorithm, seed) of the sweep as a Ray task on the cluster ``ray`` is connected to.

    Each task declares ``num_cpus=cpus_per_run`` and ``num_gpus=gpus_per_run`` (fractions let
    several runs share a GPU) and is retried up to ``max_retries`` times when its worker or node
    dies or a child is killed by a signal; the retry resumes from the run's latest checkpoint.

    Args:
        spec: the sweep.
        board: the status table.
        ray: the ``ray`` module, connected (:func:`ray_connection`).
        gpus_per_run: GPUs each task reserves (fractions share a GPU).
        cpus_per_run: CPUs each task reserves (Ray also sets the task's ``OMP_NUM_THREADS`` to it).
        max_retries: retries of a task whose worker or node dies or whose child is killed.
        echo: line printer for notes about the cluster.
        poll_s: seconds between checks of the tasks.

    Raises:
        SweepInterrupted: SIGINT or SIGTERM arrived; every task was cancelled first.

    :func:`run_sweep` has checked that ``spec.out`` is shared (:func:`check_shared_out`) before.
    """
    gpus = ray.cluster_resources().get("GPU", 0)
    if gpus and not gpus_per_run:
        echo(f"note: the cluster has {gpus:g} GPUs but --gpus-per-run is 0: runs train on CPUs")
    if gpus_per_run and not gpus:
        echo(f"note: the cluster has no GPU yet; runs wait for a node with {gpus_per_run:g} GPU")
    todo, results = _skip_done(spec, board)
    remote = ray.remote(_ray_task)
    pending = {}
    for a, s in todo:
        ref = remote.options(
            num_cpus=cpus_per_run,
            num_gpus=gpus_per_run,
            max_retries=max_retries,
            retry_exceptions=[RunInterrupted],
            name=f"town-gym {a} seed {s}",
        ).remote(spec, a, s)
        pending[ref] = (a, s)
    with _StopSignals() as stop:
        try:
            while pending and not stop.signum:
                ready, _ = ray.wait(list(pending), num_returns=len(pending), timeout=poll_s)
                for ref in ready:
                    a, s = pending.pop(ref)
                    try:
                        res = ray.get(ref)
                    except ray.exceptions.RayError as e:
                        first = str(e).strip().splitlines()
                        res = RunResult(
                            a,
                            s,
                            False,
                            f"{a} seed {s}: FAILED on Ray ({type(e).__name__}: "
                            f"{first[-1] if first else ''}), see {spec.log_path(a, s)}",
                        )
                    results.append(res)
                    board.set(a, s, "done" if res.ok else "failed", res.message)
                board.tick()
        finally:
            if pending:
                _cancel(ray, pending, board)
            board.close()
    if stop.signum:
        raise SweepInterrupted(stop.signum, len(pending))
    return results


#: Seconds the marker tasks of :func:`check_shared_out` may take (a busy cluster queues them).
SHARED_CHECK_TIMEOUT_S = 60.0


def _write_marker(folder: str, name: str) -> str:
    """The body of a marker task: write ``folder/name`` on the node it runs on; returns the host."""
    path = Path(folder) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(socket.gethostname())
    return socket.gethostname()


def check_shared_out(ray: Any, out: Path, timeout: float = SHARED_CHECK_TIMEOUT_S) -> None:
    """Check that ``out`` is the same folder on every node: a task on each node writes a marker there.

    Each alive node runs one zero-CPU task pinned to it (``NodeAffinitySchedulingStrategy``) that
    writes ``out/.sweep_shared/<node id>``; the driver then reads every marker.

    Raises:
        SweepError: a node's marker is not visible to the driver (``out`` is local to that node),
            or the marker tasks did not finish in ``timeout`` seconds.
    """
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    folder = Path(out) / ".sweep_shared"
    token = f"{os.getpid()}_{time.time_ns()}"
    nodes = [n for n in ray.nodes() if n.get("Alive")]
    task = ray.remote(_write_marker)
    refs = {
        task.options(
            num_cpus=0, scheduling_strategy=NodeAffinitySchedulingStrategy(n["NodeID"], soft=False)
        ).remote(str(folder), f"{token}_{n['NodeID']}"): n
        for n in nodes
    }
    try:
        ready, _ = ray.wait(list(refs), num_returns=len(refs), timeout=timeout)
        if len(ready) < len(refs):
            raise SweepError(
                f"the check that --out {out} is shared did not finish in {timeout:.0f} s "
                "(a node is busy or unreachable); rerun when the cluster has room"
            )
        for ref, n in refs.items():
            host = ray.get(ref)
            if not (folder / f"{token}_{n['NodeID']}").is_file():
                raise SweepError(
                    f"--out {out} is not shared: a task on node {host} ({n.get('NodeManagerAddress')}) wrote "
                    f"a marker into it that this driver does not see; put --out on storage every node "
                    "mounts at the same path (docs/cli.md, 'Running on a cluster')"
                )
    finally:
        for p in folder.glob(f"{token}_*"):
            p.unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            folder.rmdir()


def _cancel(ray, pending: dict, board: StatusBoard) -> None:
    """Cancel the tasks still pending: KeyboardInterrupt in each (its child group is stopped), then force."""
    for ref in pending:
        ray.cancel(ref)
    _, left = ray.wait(list(pending), num_returns=len(pending), timeout=STOP_GRACE_S + 5)
    for ref in left:
        ray.cancel(ref, force=True)  # kills the worker; PR_SET_PDEATHSIG takes its children along
    for a, s in pending.values():
        board.set(a, s, "stopped", f"{a} seed {s}: stopped")


# --------------------------------------------------------------------------------------------
# the command: its options checked, then the sweep run


class SweepUsageError(ValueError):
    """Options of ``town-gym sweep`` that do not fit together (the command prints a usage error)."""


class SweepNotStarted(SweepError):
    """The sweep cannot reach its cluster or lock its output folder; nothing was written.

    The message is the cause's first line (its type's name when it has none).
    """


@dataclass(frozen=True)
class Backend:
    """Where a sweep's runs go, its options resolved by :func:`plan_sweep`.

    Attributes:
        name: ``"local"`` (processes on this machine) or ``"ray"`` (one Ray task per run).
        jobs: local: runs at a time.
        address: ray: the cluster's address (auto, HOST:PORT, ray://HOST:10001 or local).
        gpus_per_run: ray: GPUs each run reserves (fractions share a GPU).
        cpus_per_run: ray: CPUs each run reserves.
        max_retries: ray: retries of a run whose worker or node dies.
    """

    name: str
    jobs: int = 1
    address: str = "auto"
    gpus_per_run: float = 0.0
    cpus_per_run: float = 1.0
    max_retries: int = 3


def _first_line(e: BaseException) -> str:
    """The first line of an error's message (its type's name when it has none)."""
    lines = str(e).strip().splitlines()
    return lines[0] if lines else type(e).__name__


def plan_sweep(
    algos: str | None,
    seeds: str = "2,3,4,5,6",
    budget: str = "paper",
    steps: int | None = None,
    sets: Sequence[str] = (),
    out: Path = Path("runs"),
    device: str = "auto",
    towns: str | None = None,
    episodes: int = 60,
    backend: str = "local",
    jobs: int | None = None,
    address: str | None = None,
    gpus_per_run: float | None = None,
    cpus_per_run: float | None = None,
    max_retries: int | None = None,
    refresh: float = 5.0,
) -> tuple[SweepSpec, Backend]:
    """Check the options of ``town-gym sweep`` and resolve them into the grid and its backend.

    The arguments are the command's options (``algos``, ``seeds`` and ``towns`` comma-separated;
    ``None``: not given, the backend's default). Every check runs before anything is written: the
    options, then (ray) that a cluster answers at the address, then each algorithm's run config.

    Raises:
        SweepUsageError: an option is empty, out of range, or one of the other backend.
        SweepNotStarted: no Ray cluster answers at ``address``.
    """
    from cli import protocol, registry

    algo_list, seed_list = comma_list(algos), comma_list(seeds)
    if not algo_list:
        raise SweepUsageError(
            "--algos is empty; name the algorithms to run (or pass --status OUT to watch a sweep)"
        )
    try:
        seed_ints = [int(s) for s in seed_list]
    except ValueError as e:
        raise SweepUsageError(f"--seeds must be integers, got {seeds!r}") from e
    if not seed_ints:
        raise SweepUsageError("--seeds is empty; name the training seeds (paper: 2,3,4,5,6)")
    if episodes < 1 or refresh <= 0:
        raise SweepUsageError("--episodes must be at least 1 and --refresh positive (seconds)")
    ray_opts = {
        "--address": address,
        "--gpus-per-run": gpus_per_run,
        "--cpus-per-run": cpus_per_run,
        "--max-retries": max_retries,
    }
    if backend == "local":
        given = [k for k, v in ray_opts.items() if v is not None]
        if given:
            raise SweepUsageError(f"{given[0]} is an option of --backend ray")
        jobs = 1 if jobs is None else jobs
        if jobs < 1:
            raise SweepUsageError("--jobs must be at least 1")
        plan = Backend("local", jobs=jobs)
    else:
        if jobs is not None:
            raise SweepUsageError(
                "--jobs is for --backend local; on Ray, --cpus-per-run/--gpus-per-run and the cluster decide"
            )
        plan = Backend(
            "ray",
            address=address or "auto",
            gpus_per_run=0.0 if gpus_per_run is None else gpus_per_run,
            cpus_per_run=1.0 if cpus_per_run is None else cpus_per_run,
            max_retries=3 if max_retries is None else max_retries,
        )
        if plan.gpus_per_run < 0 or plan.cpus_per_run <= 0 or plan.max_retries < 0:
            raise SweepUsageError("--gpus-per-run and --max-retries must be >= 0 and --cpus-per-run > 0")
        if device.startswith("cuda") and plan.gpus_per_run == 0:
            raise SweepUsageError(f"--device {device} needs --gpus-per-run > 0 on the ray backend")
        ray_mod = sys.modules.get("ray")  # an initialised Ray (a test's own cluster) is used as it is
        if plan.address != "local" and not (ray_mod is not None and ray_mod.is_initialized()):
            try:  # before the configs are built: a wrong address is told in a second, not a minute
                check_reachable(plan.address)
            except SweepError as e:
                raise SweepNotStarted(_first_line(e)) from e
    for a in algo_list:
        if a == registry.FOLLOWER:
            continue
        try:
            protocol.make_run_config(a, seed_ints[0], budget, steps, None, None, device, sets)
        except (registry.RegistryError, protocol.ConfigError, ValueError, TypeError) as e:
            raise SweepUsageError(str(e).splitlines()[0]) from e
    spec = SweepSpec(
        tuple(algo_list),
        tuple(seed_ints),
        Path(out).absolute(),
        budget,
        steps,
        tuple(sets),
        device,
        tuple(comma_list(towns)),
        episodes,
    )
    return spec, plan


def run_sweep(
    spec: SweepSpec,
    backend: Backend,
    refresh: float = 5.0,
    echo: Callable[[str], None] = print,
    live: bool = False,
) -> list[RunResult]:
    """Run a planned sweep (:func:`plan_sweep`): connect, lock ``OUT``, run every run to its end.

    Args:
        spec: the grid.
        backend: where the runs go.
        refresh: seconds between updates of the status table.
        echo: line printer (the table, notes about the cluster).
        live: redraw the table in place (a terminal).

    Returns:
        How each run ended, in the grid's order (algorithms outermost).

    Raises:
        SweepNotStarted: the cluster or the sweep lock could not be had, or ``OUT`` is not
            shared by the cluster's nodes; no run was started.
        SweepInterrupted: SIGINT or SIGTERM stopped the sweep (while connecting, too).
    """
    with contextlib.ExitStack() as stack:
        try:  # connect before the first file is written: a sweep that cannot start leaves nothing
            ray = stack.enter_context(ray_connection(backend.address)) if backend.name == "ray" else None
            stack.enter_context(runlock.sweep_lock(spec.out))
            if ray is not None:  # every node must see OUT before a run starts (one line if not)
                check_shared_out(ray, spec.out)
        except (SweepError, runlock.LockedError, OSError) as e:
            raise SweepNotStarted(_first_line(e)) from e
        board = StatusBoard(spec, backend.name, refresh, echo, live=live)
        if backend.name == "local":
            results = run_local(spec, backend.jobs, board)
        else:
            results = run_ray(
                spec, board, ray, backend.gpus_per_run, backend.cpus_per_run, backend.max_retries, echo=echo
            )
    order = {r: i for i, r in enumerate(spec.runs())}
    return sorted(results, key=lambda r: order[(r.algo, r.seed)])

if __name__ == "__main__":
    if len(sys.argv) > 4 and sys.argv[1] == EXEC_FLAG and sys.argv[3] == "--":
        exec_with_parent(int(sys.argv[2]), sys.argv[4:])
    sys.exit(
        f"usage: python -m cli.sweep {EXEC_FLAG} PARENT_PID -- COMMAND...  (started by `town-gym sweep`)"
    )
