"""RunDir owns every path of a run: its layout tree names them all, and the user docs show the same tree."""

import inspect
import json
import typing
from pathlib import Path

import pytest

import cli.rundir
from cli import resume
from cli.evaluation import eval_folder, shift_label
from cli.rundir import RUN_ENTRIES, RunDir, RunFileError, checkpoint_step_of
from dreamer_plugin.replay import chunk_dir

ROOT = Path(__file__).resolve().parents[2]
STEP = 4096  # a sample step, shown as <N> in the layout

#: Every RunDir method that returns a path, with the arguments that show its place in the layout
#: (the step above becomes <N>); None: not a path of the layout. A new method must be added here.
METHOD_ARGS = {
    "checkpoint": [(STEP,)],
    "side_file": [(STEP, resume.RESUME_SUFFIX), (STEP, resume.REPLAY_SUFFIX)],
    "resume_logs": [(STEP,)],
    "shift_dir": [("<label>",)],
    "inside": None,  # a path read from one of the run's files, checked to lie inside the run
}


def layout(text: str) -> list[str]:
    """The paths of a ``RUN_DIR/`` tree in ``text``: the first word of each line indented under it."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip() == "RUN_DIR/")
    indent = len(lines[start]) - len(lines[start].lstrip()) + 2
    paths = []
    for line in lines[start + 1 :]:
        if not line.strip() or line.startswith("`"):
            break
        if len(line) - len(line.lstrip()) == indent:  # deeper lines continue the one above
            paths.append(line.split()[0])
    return paths


def exposed_paths() -> dict[str, str]:
    """Every path RunDir exposes, relative to the run (folders end with ``/`` only in the layout)."""
    rd = RunDir(Path("RUN_DIR"))
    hints = typing.get_type_hints
    found: dict[str, str] = {}
    for name, member in inspect.getmembers(RunDir):
        if name.startswith("_"):
            continue
        if isinstance(member, property):
            if hints(member.fget).get("return") is Path:
                found[name] = getattr(rd, name).relative_to(rd.root).as_posix()
        elif inspect.isfunction(member) and hints(member).get("return") is Path:
            assert name in METHOD_ARGS, f"RunDir.{name} returns a path: add it to the layout and METHOD_ARGS"
            for args in METHOD_ARGS[name] or ():
                rel = getattr(rd, name)(*args).relative_to(rd.root).as_posix()
                found[f"{name}{args}"] = rel.replace(str(STEP), "<N>")
    return found


def test_the_layout_tree_names_every_path_rundir_exposes():
    tree = {p.rstrip("/") for p in layout(cli.rundir.__doc__)}
    exposed = exposed_paths()
    assert {"config", "eval_meta", "replay_dir", "videos_dir", "replaced"} <= set(exposed)
    missing = {name: rel for name, rel in exposed.items() if rel not in tree}
    assert not missing, f"RunDir paths missing from the layout in cli/rundir.py: {missing}"


def test_the_user_docs_show_the_same_tree():
    docs = layout((ROOT / "docs" / "cli.md").read_text())
    assert docs == layout(cli.rundir.__doc__)


def test_the_run_entries_are_the_layout_top_level_less_lock_and_replaced_run():
    tops = {p.split("/")[0] for p in layout(cli.rundir.__doc__)}
    assert RUN_ENTRIES == tops - {"run.lock", ".replaced"}


def test_shift_dirs_round_trip(tmp_path):
    rd = RunDir(tmp_path / "run")
    assert rd.shift_dirs() == {}  # no eval/ yet
    labels = [shift_label({"weather": "fog"}), shift_label({"traffic_density": 20.0, "weather": "fog"})]
    for label in labels:
        rd.shift_dir(label).mkdir(parents=True)
    (rd.eval_dir / "shift_not_a_folder").write_text("")  # a file is no evaluation
    assert rd.shift_dirs() == {label: rd.shift_dir(label) for label in sorted(labels)}
    assert rd.shift_dir("weather=fog") == eval_folder(rd.root, {"weather": "fog"})
    assert eval_folder(rd.root) == rd.eval_dir
    with pytest.raises(ValueError, match="label"):
        rd.shift_dir("")


def test_replay_chunks_land_in_replay_dir():
    rd = RunDir(Path("run"))
    assert chunk_dir(rd.side_file(STEP, resume.REPLAY_SUFFIX)) == rd.replay_dir


def test_checkpoint_steps_round_trip(tmp_path):
    rd = RunDir(tmp_path)
    rd.checkpoints.mkdir()
    for p in (rd.checkpoint(64), rd.checkpoint(128), rd.side_file(128, resume.RESUME_SUFFIX)):
        p.write_text("")
    for odd in ("step_x.zip", "step_.zip", "step_05.zip", "step_\u00b2.zip", "notes.zip"):
        (rd.checkpoints / odd).write_text("")
    assert rd.checkpoint_steps() == [64, 128]
    assert checkpoint_step_of(rd.side_file(128, resume.RESUME_SUFFIX)) == 128
    assert checkpoint_step_of(rd.checkpoints / "step_128") is None  # no suffix: not a checkpoint file
    assert checkpoint_step_of(rd.replay_dir) is None


def test_eval_meta_is_read_through_one_reader(tmp_path):
    rd = RunDir(tmp_path)
    assert rd.read_eval_meta(missing_ok=True) is None
    with pytest.raises(RunFileError, match="evaluation record is missing"):
        rd.read_eval_meta()
    rd.eval_dir.mkdir()
    rd.eval_meta.write_text('{"eval_seed": ')
    with pytest.raises(RunFileError) as e:
        rd.read_eval_meta(missing_ok=True)
    msg = str(e.value)
    assert msg.startswith(f"{rd.eval_meta}: unreadable evaluation record") and "town-gym eval" in msg
    assert "\n" not in msg
    shift = rd.shift_dir("weather=fog")
    shift.mkdir()
    (shift / rd.eval_meta.name).write_text(json.dumps({"shift": {"weather": "fog"}}))
    assert rd.read_eval_meta(shift) == {"shift": {"weather": "fog"}}
    (shift / rd.eval_meta.name).write_text("[1, 2]")
    with pytest.raises(RunFileError, match="expected a mapping"):
        rd.read_eval_meta(shift)
