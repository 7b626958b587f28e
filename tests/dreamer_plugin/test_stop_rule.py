"""The CartPole check's stop rule: training stops after n evaluations in a row reach the threshold."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import A2C
from stable_baselines3.common.callbacks import EvalCallback

from dreamer_plugin.stop_rule import StopOnConsecutiveEvals


class ScriptedReturns(gym.Env):
    """One-step episodes whose returns follow a fixed list: one evaluation per entry (1 episode each)."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def __init__(self, returns):
        self.returns = list(returns)
        self.episodes = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(4, np.float32), {}

    def step(self, action):
        reward = self.returns[min(self.episodes, len(self.returns) - 1)]
        self.episodes += 1
        return np.zeros(4, np.float32), float(reward), True, False, {}


def steps_trained(returns, n_evals, budget=200):
    model = A2C("MlpPolicy", "CartPole-v1", n_steps=5, seed=0, device="cpu")
    stop = StopOnConsecutiveEvals(450, n_evals=n_evals)
    evals = EvalCallback(
        ScriptedReturns(returns), eval_freq=10, n_eval_episodes=1, callback_after_eval=stop, warn=False
    )
    model.learn(budget, callback=evals)
    return model.num_timesteps


def test_stops_on_the_second_of_two_evaluations_in_a_row():
    # Evaluations at 10, 20, 30, 40 env steps: 500 alone does not stop; 500, 500 stops at 40.
    assert steps_trained([500, 100, 500, 500, 100], n_evals=2) == 40


def test_a_dip_resets_the_count_and_one_evaluation_is_the_threshold_stop():
    assert steps_trained([500, 100] * 20, n_evals=2, budget=200) == 200
    assert steps_trained([100, 450, 100], n_evals=1) == 20


def test_needs_at_least_one_evaluation():
    with pytest.raises(ValueError, match="n_evals=0"):
        StopOnConsecutiveEvals(450, n_evals=0)
