"""examples/episode_terms.py: a run's validation episodes, term by term (the camera check's diagnostic)."""

import pytest
from click.testing import CliRunner

from cli import protocol
from cli.main import cli
from town_gym.task.reward import TERM_NAMES


@pytest.fixture(scope="module")
def follower_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "follower"
    res = CliRunner().invoke(cli, ["train", "--algo", "follower", "--out", str(out), "--no-progress"])
    assert res.exit_code == 0, res.output
    return out


def test_the_terms_add_up_to_the_return_of_the_validation_episodes(follower_run, load_example):
    mod = load_example("episode_terms")
    step, rows = mod.episode_rows(follower_run, None, 2)
    specs = protocol.validation_episodes(2)
    assert [(r["town"], r["route"]) for r in rows] == [(s.town, s.route) for s in specs]
    for r in rows:
        assert r["return"] == pytest.approx(sum(r[t] for t in TERM_NAMES), abs=0.1 * len(TERM_NAMES))
        # the privileged follower drives its route: it ends at the goal, near its lane centre
        assert r["termination"] == "goal" and r["goal"] == 200.0 and r["progress"] > 0
        assert r["lateral"] > -0.15 * r["progress"]  # a weaving camera agent: about -1.0x


def test_a_missing_checkpoint_step_names_the_saved_ones(follower_run, load_example):
    mod = load_example("episode_terms")
    with pytest.raises(SystemExit, match="no checkpoint of step 5000"):
        mod.episode_rows(follower_run, 5000, 1)


def test_where_the_episode_ended_along_its_route(follower_run, load_example):
    mod = load_example("episode_terms")
    _, rows = mod.episode_rows(follower_run, None, 2)
    for r in rows:
        # every protocol route turns (docs/routes.md): its first turn lies inside the route
        assert 0 < r["turn_at_m"] < r["route_m"]
        # the follower reaches the goal: within the goal radius of the route's end
        assert r["progress_m"] == pytest.approx(r["route_m"], abs=2.5)


@pytest.mark.parametrize(
    "flag, expected", [([], False), (["--deterministic"], True), (["--no-deterministic"], False)]
)
def test_the_policy_mode_is_taken_only_when_asked(follower_run, load_example, monkeypatch, flag, expected):
    # the camera check compares a checkpoint's sampled and mode actions on the same episodes
    mod = load_example("episode_terms")
    seen = []
    real = mod.load_selected_actor

    def spy(rd, cfg, device, deterministic=False):
        seen.append(deterministic)
        return real(rd, cfg, device, deterministic=deterministic)

    monkeypatch.setattr(mod, "load_selected_actor", spy)
    mod.main([str(follower_run), "--episodes", "1", *flag])
    assert seen == [expected]


def test_action_use_names_the_most_used_action_and_its_share(load_example):
    from collections import Counter

    mod = load_example("episode_terms")
    # index 77 = steer bin 3 (straight) x longitudinal bin 14 (+0.4 throttle); 15 = steer -0.5, +0.5
    use = mod.action_use(Counter({77: 30, 15: 10}))
    assert use == {
        "distinct_actions": 2,
        "top_action": 77,
        "top_steer": 0.0,
        "top_long": 0.4,
        "top_share": 0.75,
    }
    assert mod.action_use(Counter()) == {}
