"""Slow learning check: DreamerV3 at the debug size learns CartPole-v1 on CPU.

Budget: at most 20,000 env steps at the preset's own train_ratio 512 (one update of 16 x 32
steps per env step after the 1,024-step prefill: at most about 19,000 updates), one torch thread.
Training stops once two 10-episode evaluations in a row (2,000 env steps apart) reach 450; one
evaluation alone stopped seed 1 twice on a policy that was not yet stable (458 and 475, final 10
episodes 436 and 423). The final 10-episode mean must then be at least 450, on each of 3 seeds
(the recorded runs and wall times are in docs/dreamer.md: under an hour of one core per seed).
"""

import gymnasium as gym
import pytest
import torch
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

from dreamer_plugin import DreamerV3
from dreamer_plugin.stop_rule import StopOnConsecutiveEvals


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_debug_size_learns_cartpole(seed):
    torch.set_num_threads(1)
    model = DreamerV3("MlpPolicy", Monitor(gym.make("CartPole-v1")), seed=seed, size="debug")
    eval_env = Monitor(gym.make("CartPole-v1"))
    stop = StopOnConsecutiveEvals(450, n_evals=2)
    model.learn(
        20_000, callback=EvalCallback(eval_env, eval_freq=2000, n_eval_episodes=10, callback_after_eval=stop)
    )
    mean, _ = evaluate_policy(model, eval_env, n_eval_episodes=10, deterministic=True)
    assert mean >= 450, f"seed {seed}: mean return {mean:.0f} after {model.num_timesteps} env steps"
