import math

import pytest

from town_gym.task.reward import TERM_NAMES, RewardInputs, reward_terms, slow_term, total

DT = 0.05


def q(**kw):
    base = dict(delta_progress=0.0, d_lat=0.0, e_head=0.0, v_par=5.0, v_perp=0.0, wrong_lane=False,
                off_road=False, n_invasions=0, n_collisions=0, goal=False, speed_kmh=18.0, n_slow=0)
    base.update(kw)
    return RewardInputs(**base)


def test_ideal_step_costs_only_the_constant():
    t = reward_terms(q(), DT)
    assert set(t) == set(TERM_NAMES)
    assert total(t) == pytest.approx(-0.05)
    assert t["step"] == -0.05


@pytest.mark.parametrize("dp,expected", [(0.2, 10.0), (0.5, 25.0), (0.9, 25.0), (-0.3, -15.0), (-2.0, -25.0)])
def test_progress_term_clipped(dp, expected):
    assert reward_terms(q(delta_progress=dp), DT)["progress"] == pytest.approx(expected)


@pytest.mark.parametrize("d,expected", [(0.5, -2.5), (1.5, -22.5), (4.0, -22.5)])
def test_lateral_term(d, expected):
    assert reward_terms(q(d_lat=d), DT)["lateral"] == pytest.approx(expected)


@pytest.mark.parametrize("e,expected", [(0.1, -0.5), (0.5, -12.5), (1.0, -12.5)])
def test_heading_term(e, expected):
    assert reward_terms(q(e_head=e), DT)["heading"] == pytest.approx(expected)


def test_velocity_terms():
    t = reward_terms(q(v_par=2.0, v_perp=-0.5), DT)
    assert t["speed_tracking"] == pytest.approx(-3.0)
    assert t["lateral_speed"] == pytest.approx(-1.0)
    assert t["backward"] == 0.0
    t = reward_terms(q(v_par=-1.0), DT)
    assert t["speed_tracking"] == pytest.approx(-6.0)
    assert t["backward"] == -2.0
    assert reward_terms(q(v_par=-0.5), DT)["backward"] == 0.0  # strictly below -0.5


def test_indicator_and_event_terms():
    t = reward_terms(q(wrong_lane=True, off_road=True, n_invasions=2, n_collisions=1, goal=True), DT)
    assert t["wrong_lane"] == -20.0 and t["off_road"] == -20.0
    assert t["invasion"] == -10.0 and t["collision"] == -500.0 and t["goal"] == 200.0


def test_slow_term():
    assert slow_term(1.0, 0, DT) == 0.0  # at the threshold: inactive
    assert slow_term(0.99, 1, DT) == -2.0
    assert slow_term(0.0, 199, DT) == -2.0
    assert slow_term(0.0, 200, DT) == -50.0
    assert slow_term(0.0, 250, DT) == -50.0
    assert slow_term(0.0, 100, 0.1) == -50.0  # 10 / dt steps


def test_sum_equals_equation():
    inp = q(delta_progress=0.31, d_lat=0.7, e_head=0.2, v_par=3.3, v_perp=0.4, wrong_lane=True,
            n_invasions=1, speed_kmh=0.5, n_slow=3)
    eq = 50 * 0.31 - 10 * 0.7**2 - 20 - 50 * 0.2**2 - (abs(3.3 - 5) + 2 * 0.4 + 0) - 2 - 5 - 0.05
    assert total(reward_terms(inp, DT)) == pytest.approx(eq)
    assert math.isclose(sum(reward_terms(inp, DT).values()), total(reward_terms(inp, DT)))
