import numpy as np
import pytest

from town_gym.vehicle.actions import (
    ACTION_TABLE,
    LONG_BINS,
    N_ACTIONS,
    STEER_BINS,
    control_to_index,
    index_to_control,
    validate_action,
)


def test_table_shape_and_bins():
    assert ACTION_TABLE.shape == (147, 3) == (N_ACTIONS, 3)
    assert STEER_BINS == (-0.5, -0.25, -0.1, 0.0, 0.1, 0.25, 0.5)
    assert LONG_BINS == tuple(round(k / 10, 1) for k in range(-10, 11))
    assert LONG_BINS[0] == -1.0 and LONG_BINS[10] == 0.0 and LONG_BINS[-1] == 1.0
    assert LONG_BINS[13] == 0.3  # exact decimal, not 0.30000000000000004
    assert not ACTION_TABLE.flags.writeable


def test_index_layout():
    for i_s, steer in enumerate(STEER_BINS):
        for i_l, lon in enumerate(LONG_BINS):
            i = i_s * 21 + i_l
            s, t, b = index_to_control(i)
            assert s == steer
            assert t == max(lon, 0.0) and b == max(-lon, 0.0)
            assert t == 0.0 or b == 0.0
            assert tuple(ACTION_TABLE[i]) == (s, t, b)


def test_round_trip_both_ways():
    for i in range(N_ACTIONS):
        assert control_to_index(*index_to_control(i)) == i
    assert control_to_index(0.0, 1.0, 0.0) == 3 * 21 + 20
    assert control_to_index(-0.5, 0.0, 1.0) == 0
    assert control_to_index(0.5, 1.0, 0.0) == 146


def test_nearest_bin_for_other_values():
    assert control_to_index(0.04, 0.0, 0.0) == 3 * 21 + 10  # nearest steer 0.0
    assert control_to_index(0.07, 0.0, 0.0) == 4 * 21 + 10  # nearest steer 0.1
    assert control_to_index(-0.9, 0.0, 0.0) == 0 * 21 + 10  # beyond the outer bin
    assert control_to_index(0.0, 0.33, 0.0) == 3 * 21 + 13
    assert control_to_index(0.0, 2.0, 0.0) == 3 * 21 + 20
    assert control_to_index(0.0, 0.5, 0.2) == 3 * 21 + 13  # net command 0.3


@pytest.mark.parametrize("bad", [147, -1, 2.5, "3", None, True, np.array([1, 2]), np.zeros((1, 1), int),
                                 np.array(1.0)])
def test_invalid_actions_raise(bad):
    with pytest.raises(ValueError, match="action"):
        validate_action(bad)


@pytest.mark.parametrize("ok", [0, 146, np.int64(5), np.array(7), np.array([9])])
def test_valid_action_forms(ok):
    assert isinstance(validate_action(ok), int)


def test_control_to_index_rejects_nan():
    with pytest.raises(ValueError, match="steer"):
        control_to_index(float("nan"), 0.0, 0.0)
