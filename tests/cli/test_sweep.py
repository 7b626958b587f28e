"""`town-gym sweep`: a killed local sweep leaves no child behind; the Ray backend runs, retries, resumes.

The Ray tests share one local cluster of their own (``ray.init(address="local", num_cpus=2)``,
also when another cluster runs on the machine) and one sweep of two ``debug`` runs, during which
the Ray worker training one of them is SIGKILLed.
"""

import json
import os
import signal
import subprocess
import sys
import threading
import time
import types
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli import sweep as sweepmod
from cli.main import cli
from cli.rundir import RunDir, read_csv
from cli.runlock import read_holder, run_lock
from cli.sweep import StatusBoard, SweepError, SweepSpec, import_ray

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"),
    reason="reads /proc; children die with the sweep via PR_SET_PDEATHSIG",
)


def _stat(pid):
    """(state, ppid) of a process from /proc, None when it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    fields = text[text.rindex(")") + 2 :].split()
    return fields[0], int(fields[1])


def _alive(pid):
    """Whether any thread of process ``pid`` still runs.

    An orphan's zombie waits for a reaper and runs nothing. But a killed multi-threaded process
    shows its main thread as a zombie while its other threads are still exiting, and those still
    hold the process's files (and so its run lock): look at every thread.
    """
    try:
        tasks = [t.name for t in Path(f"/proc/{pid}/task").iterdir()]
    except (FileNotFoundError, ProcessLookupError):
        return False
    for tid in tasks:
        try:
            text = Path(f"/proc/{pid}/task/{tid}/stat").read_text()
        except (FileNotFoundError, ProcessLookupError):
            continue
        if text[text.rindex(")") + 2 :].split()[0] != "Z":
            return True
    return False


def _children(pid):
    found = set()
    for p in Path("/proc").iterdir():
        if p.name.isdigit() and (st := _stat(int(p.name))) is not None and st[1] == pid:
            found.add(int(p.name))
    return found


def _wait_for(cond, timeout, what):
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def _validated(rd):
    """Checkpoint steps that have their selection row (the steps a resume may start from)."""
    return sorted(set(rd.checkpoint_steps()) & {int(r["step"]) for r in read_csv(rd.selection_csv)})


# --------------------------------------------------------------------------------------------
# local backend


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_killed_local_sweep_leaves_no_live_child(tmp_path, sig):
    out, printed = tmp_path / "sweep", tmp_path / "sweep.out"
    rd = RunDir(out / "ppo" / "seed_2")
    cmd = [sys.executable, "-m", "cli.main", "sweep", "--algos", "ppo", "--seeds", "2", "--budget", "debug"]
    cmd += ["--steps", "100000", "--episodes", "1", "--out", str(out), "--refresh", "0.5"]
    with open(printed, "w") as f:
        sweep = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT)
    train = None
    try:
        _wait_for(lambda: read_holder(rd.lock_file) is not None, 300, "the child train to take its lock")
        train = read_holder(rd.lock_file).pid
        assert train in _children(sweep.pid) and os.getpgid(train) == train  # own process group
        # progress while it runs: a line on stdout, the status file, and --status from elsewhere
        _wait_for(lambda: "ppo seed 2: training" in printed.read_text(), 30, "a progress line")
        status = CliRunner().invoke(cli, ["sweep", "--status", str(out)])
        assert status.exit_code == 0, status.output
        assert "ppo seed 2  training" in status.output and "running, last update" in status.output
        kids = _children(sweep.pid)
        sweep.send_signal(sig)
        rc = sweep.wait(timeout=60)
        _wait_for(lambda: not any(_alive(k) for k in kids), 30, f"children {kids} to die")
    finally:
        if sweep.poll() is None:
            sweep.kill()
        if train is not None and _alive(train):
            os.kill(train, signal.SIGKILL)
    assert rc == -signal.SIGKILL if sig == signal.SIGKILL else rc == 128 + signal.SIGTERM
    if sig == signal.SIGTERM:
        assert "sweep stopped by SIGTERM: 1 running run(s) stopped" in printed.read_text()
        doc = json.loads((out / "sweep_status.json").read_text())
        assert doc["runs"][0]["state"] == "stopped"
    with run_lock(rd.root) as lock:  # nothing holds the run: a re-run can resume it
        assert lock.held


def test_sweep_option_errors(tmp_path):
    def fails(args, needle):
        res = CliRunner().invoke(cli, ["sweep", *args, "--out", str(tmp_path)])
        assert res.exit_code == 2 and needle in res.output.strip().splitlines()[-1], res.output

    fails(["--algos", "ppo", "--gpus-per-run", "1"], "--gpus-per-run is an option of --backend ray")
    fails(["--algos", "ppo", "--backend", "ray", "--jobs", "2"], "--jobs is for --backend local")
    fails(["--algos", "ppo", "--backend", "ray", "--device", "cuda"], "needs --gpus-per-run > 0")
    fails(["--seeds", "2"], "--algos is empty")
    res = CliRunner().invoke(cli, ["sweep", "--status", str(tmp_path)])
    assert res.exit_code == 1 and "sweep_status.json does not exist" in res.output
    assert not list(tmp_path.iterdir())


def test_missing_ray_gives_the_install_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    with pytest.raises(SweepError, match=r"pip install 'town-gym\[ray\]'"):
        import_ray()


# --------------------------------------------------------------------------------------------
# Ray backend

STEPS = 1024  # 8 validations of 128 steps: time to kill a worker between two of them


@pytest.fixture(scope="module")
def ray_cluster():
    import ray

    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


@pytest.fixture(scope="module")
def ray_sweep(ray_cluster, tmp_path_factory):
    """One Ray sweep of ppo seeds 2 and 3; seed 3's worker is SIGKILLed after its first validation."""
    out = tmp_path_factory.mktemp("ray_sweep")
    victim = RunDir(out / "ppo" / "seed_3")
    killed = {}

    def kill_worker_mid_training():
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline:
            h = read_holder(victim.lock_file)
            if h and "town-gym train" in h.command and victim.selection_csv.is_file():
                worker = _stat(h.pid)[1]  # the train process's parent: the Ray worker running the task
                killed["worker_cmdline"] = Path(f"/proc/{worker}/cmdline").read_bytes()
                os.kill(worker, signal.SIGKILL)
                _wait_for(lambda pid=h.pid: not _alive(pid), 30, "the train child to die with its worker")
                killed["validated"] = _validated(victim)
                killed["checkpoints"] = victim.checkpoint_steps()
                return
            time.sleep(0.05)

    watcher = threading.Thread(target=kill_worker_mid_training, daemon=True)
    watcher.start()
    t0 = time.monotonic()
    args = ["sweep", "--backend", "ray", "--algos", "ppo", "--seeds", "2,3", "--budget", "debug"]
    args += [
        "--steps",
        str(STEPS),
        "--towns",
        "Town03",
        "--episodes",
        "1",
        "--out",
        str(out),
        "--refresh",
        "0.5",
    ]
    res = CliRunner().invoke(cli, args)
    watcher.join(timeout=5)
    return out, res, killed, time.monotonic() - t0


def test_ray_sweep_runs_two_runs_end_to_end(ray_sweep):
    out, res, _, wall = ray_sweep
    print(f"ray sweep of two runs with one worker killed: {wall:.0f} s")
    assert res.exit_code == 0, res.output
    assert "ppo seed 2: trained and evaluated" in res.output
    for seed in (2, 3):
        rd = RunDir(out / "ppo" / f"seed_{seed}")
        assert rd.status() == "evaluated"
        assert set(json.loads(rd.aggregates_json.read_text())) == {"Town03"}  # --towns reached eval
        assert "[sweep" in res.output and f"ppo seed {seed}: training" in res.output  # live progress
    doc = json.loads((out / "sweep_status.json").read_text())
    assert doc["backend"] == "ray" and doc["finished"]
    assert [(r["seed"], r["state"], r["steps"]) for r in doc["runs"]] == [
        (2, "done", STEPS),
        (3, "done", STEPS),
    ]
    again = CliRunner().invoke(
        cli, ["sweep", "--backend", "ray", "--algos", "ppo", "--seeds", "2,3", "--out", str(out)]
    )
    assert again.exit_code == 0, again.output
    assert "ppo seed 2: done, skipped" in again.output and "ppo seed 3: done, skipped" in again.output


def test_ray_retries_a_killed_worker_and_resumes(ray_sweep):
    out, res, killed, _ = ray_sweep
    assert "validated" in killed, "seed 3 finished training before its worker could be killed"
    assert b"ray::" in killed["worker_cmdline"]  # it was the Ray worker that died, not the train
    # A resume starts from the latest complete checkpoint. The kill may cut the validation of
    # that checkpoint short (checkpoint written, selection row not yet): then the resumed run
    # validates it again, so the start is the latest checkpoint, validated or not.
    start = killed["checkpoints"][-1]
    assert killed["validated"] and killed["validated"][-1] in (start, start - 128)
    assert 128 <= start < STEPS
    assert "ppo seed 3: resumed and evaluated" in res.output, res.output
    rd = RunDir(out / "ppo" / "seed_3")
    log = (out / "sweep_logs" / "ppo_seed_3.log").read_text()
    assert f"resuming {rd.root} from step {start}" in log
    assert [line.split()[4] for line in log.splitlines() if line.startswith("$ ")] == [
        "train",
        "train",
        "eval",
    ]
    # the two attempts wrote one validation per step
    assert [int(r["step"]) for r in read_csv(rd.selection_csv)] == list(range(128, STEPS + 1, 128))


# --------------------------------------------------------------------------------------------
# Ray: connecting, the shared-folder check, stopping


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_bad_ray_address_fails_at_once_with_one_line(tmp_path):
    port = _free_port()
    cmd = [sys.executable, "-m", "cli.main", "sweep", "--backend", "ray", "--address", f"127.0.0.1:{port}"]
    t0 = time.monotonic()
    res = subprocess.run(
        [*cmd, "--algos", "ppo", "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120
    )
    assert time.monotonic() - t0 < 60
    assert res.returncode == 1, res.stderr
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and f"no Ray cluster answers at 127.0.0.1:{port}" in lines[0], res.stderr
    assert not (tmp_path / "out").exists()


class _FakeRay:
    """Two alive nodes; the marker task of the second writes where the driver does not look."""

    def __init__(self, elsewhere):
        self.elsewhere = elsewhere

    def nodes(self):
        return [
            {"Alive": True, "NodeID": n * 56, "NodeManagerAddress": f"10.0.0.{i}"} for i, n in enumerate("ab")
        ]

    def remote(self, fn):
        fake = self

        class Task:
            def options(self, **kwargs):
                node = kwargs["scheduling_strategy"].node_id
                return types.SimpleNamespace(
                    remote=lambda folder, name: (
                        fn(folder if node[0] == "a" else str(fake.elsewhere), name),
                        node,
                    )
                )

        return Task()

    def wait(self, refs, num_returns, timeout):
        return refs, []

    def get(self, ref):
        return ref[0]


def test_the_driver_refuses_an_out_folder_the_workers_do_not_share(tmp_path):
    with pytest.raises(SweepError, match=r"--out .* is not shared: a task on node .* \(10.0.0.1\)"):
        sweepmod.check_shared_out(_FakeRay(tmp_path / "node_b_disk"), tmp_path / "out")
    assert list((tmp_path / "node_b_disk").iterdir())  # node b wrote its marker, on its own disk
    assert not (tmp_path / "out" / ".sweep_shared").exists()  # the driver's markers are cleaned up


def test_a_sweep_whose_out_is_not_shared_stops_with_one_line_before_any_run(tmp_path, monkeypatch):
    import contextlib

    monkeypatch.setattr(
        sweepmod, "ray_connection", lambda address: contextlib.nullcontext(_FakeRay(tmp_path / "node_b_disk"))
    )
    out = tmp_path / "out"
    res = CliRunner().invoke(
        cli,
        ["sweep", "--algos", "ppo", "--seeds", "2", "--budget", "debug", "--backend", "ray",
         "--address", "10.0.0.1:6379", "--out", str(out)],
    )
    assert res.exit_code == 1, res.output
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "is not shared: a task on node" in lines[0], lines
    assert "Traceback" not in res.output
    assert not (out / "ppo").exists()  # no run was started


def test_a_stopped_run_is_named_once(tmp_path):
    lines = []
    board = StatusBoard(SweepSpec(("ppo",), (2,), tmp_path), "local", 0.0, lines.append)
    board.set("ppo", 2, "stopped", "ppo seed 2: stopped")
    board.tick(force=True)
    assert len(lines) == 1 and lines[0].count("ppo seed 2") == 1 and lines[0].count("stopped") == 1, lines


def test_ctrl_c_is_answered_within_two_seconds(tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "cli.main", "sweep", "--algos", "ppo", "--seeds", "2", "--budget", "debug"]
    cmd += ["--steps", "100000", "--out", str(out)]
    sweep = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(lambda: read_holder(RunDir(out / "ppo" / "seed_2").lock_file) is not None, 300, "train")
        t0 = time.monotonic()
        sweep.send_signal(signal.SIGINT)
        first = sweep.stderr.readline()
        answered = time.monotonic() - t0
        rest = sweep.communicate(timeout=60)[1]
    finally:
        if sweep.poll() is None:
            sweep.kill()
            sweep.wait()
    assert answered < 2.0 and "sweep: SIGINT received, stopping the running runs" in first, first
    assert sweep.returncode == 130 and "sweep stopped by SIGINT" in rest and "Aborted!" not in rest, rest


@pytest.mark.slow
def test_a_token_auth_cluster_works_as_the_docs_say(tmp_path):
    """docs/cli.md's cluster steps with the installed Ray: token made, cluster started, sweep connects."""
    import tempfile

    ray_bin = Path(sys.executable).with_name("ray")
    home = tmp_path / "home"
    home.mkdir()
    cache = os.environ.get("TOWN_GYM_CACHE", str(Path.home() / ".cache" / "town_gym"))  # not a new HOME's
    env = {**os.environ, "HOME": str(home), "RAY_AUTH_MODE": "token", "TOWN_GYM_CACHE": cache}
    env.pop("RAY_ADDRESS", None)
    subprocess.run([ray_bin, "get-auth-token", "--generate"], env=env, check=True, capture_output=True)
    assert (home / ".ray" / "auth_token").is_file()
    port = _free_port()
    temp_dir = tempfile.mkdtemp(prefix="/tmp/rt")  # short: Ray's socket paths must fit 107 bytes
    head = subprocess.Popen(
        [
            ray_bin,
            "start",
            "--head",
            f"--port={port}",
            "--num-cpus=1",
            "--include-dashboard=false",
            "--block",
            f"--temp-dir={temp_dir}",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        sweep = [
            sys.executable,
            "-m",
            "cli.main",
            "sweep",
            "--backend",
            "ray",
            "--address",
            f"127.0.0.1:{port}",
        ]
        sweep += ["--algos", "follower", "--seeds", "0", "--towns", "Town03", "--episodes", "1"]
        deadline = time.monotonic() + 120
        while True:  # the head takes a few seconds to listen
            res = subprocess.run(
                [*sweep, "--out", str(tmp_path / "out")], env=env, capture_output=True, text=True
            )
            if (
                res.returncode == 0
                or time.monotonic() > deadline
                or "no Ray cluster answers" not in res.stderr
            ):
                break
            time.sleep(2)
        assert res.returncode == 0, res.stdout + res.stderr
        assert "all 1 runs evaluated" in res.stdout
        other = tmp_path / "no_token"  # a driver without the token: one line, at once
        other.mkdir()
        t0 = time.monotonic()
        res = subprocess.run(
            [*sweep, "--out", str(tmp_path / "out2")],
            env={**env, "HOME": str(other)},
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert res.returncode == 1 and time.monotonic() - t0 < 60, res.stderr
        assert "cannot connect to a Ray cluster" in res.stderr.strip().splitlines()[-1], res.stderr
    finally:
        os.killpg(head.pid, signal.SIGTERM)
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
            head.wait()
