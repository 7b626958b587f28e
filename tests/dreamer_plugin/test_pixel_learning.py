"""The CNN path learns from pixels: a fast check on real camera frames, a slow one on a pixel task.

Fast: 100 updates on camera frames of the source towns, driven by the route follower so that the
frames change, must lower the world model's image loss on held-out replayed sequences below the
mean-frame level, the least loss a decoder that does not see its input can reach. The control is
the same model trained with its encoder blinded (it sees zeros): it stays above that level. (A
frozen random encoder is no control: its features carry the frames too, and after 300 updates its
loss was within 2 % of the trained encoder's, 22.7 against 22.4, docs/dreamer.md.)

Slow (``pytest -m slow``): DreamerV3 with a small CNN learns :class:`~dreamer_plugin.envs.PixelReach`
from 16 x 16 images alone, to a mean return no policy reaches by chance (random 2.6, best constant
2.7, best 18.3), within about 15 minutes of one core (docs/dreamer.md, "Camera driving check").
"""

import copy

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

from dreamer_plugin import DreamerV3
from dreamer_plugin.envs import PixelReach
from dreamer_plugin.stop_rule import StopOnConsecutiveEvals
from town_gym.vehicle.follower import RouteFollower

TINY_CNN = dict(
    deter=64, hidden=64, units=64, stoch=8, classes=8, mlp_layers=1, head_layers=1, cnn_depth=8
)
REACH_THRESHOLD = 12.0  # mean return over 20 episodes; chance is at most 2.7 (PixelReach.chance_return)


class FollowerDrives(gym.Wrapper):
    """The route follower drives whatever the agent asks, so that the replayed frames move."""

    def reset(self, **kwargs):
        self.follower = RouteFollower()
        return self.env.reset(**kwargs)

    def step(self, action):
        return self.env.step(int(self.follower.act(self.env.unwrapped)))


def _image_loss(model, batch) -> float:
    model.policy.set_training_mode(False)
    with torch.no_grad():
        _, _, metrics = model.policy.wm.loss(batch)
    return float(metrics["loss_dec"])


def test_updates_on_camera_frames_lower_the_image_loss_below_what_a_blind_decoder_reaches(monkeypatch):
    env = FollowerDrives(
        gym.make("TownGym/SourceTowns-v0", camera={"width": 32, "height": 32}, max_episode_steps=150)
    )
    no_updates = dict(batch_size=8, batch_length=16, prefill=10**9, train_ratio=0, model_lr=3e-3)
    model = DreamerV3("CnnPolicy", env, seed=0, size="debug", **no_updates, **TINY_CNN)
    model.learn(450)  # all prefill: the follower's frames, no update
    held_out = model._batch_to_device(model.replay_buffer.sample(16, 16))
    frames = model.policy.wm.images(held_out)
    mean_frame = float(((frames - frames.mean((0, 1), keepdim=True)) ** 2).sum() / (16 * 16))
    start = copy.deepcopy(model.policy.state_dict())
    encoder = model.policy.wm.cnn.forward

    def train(blind: bool) -> float:
        model.policy.load_state_dict(start)
        model.model_opt = torch.optim.Adam(model.policy.wm.parameters(), lr=3e-3, eps=1e-8)
        monkeypatch.setattr(
            model.policy.wm.cnn, "forward", (lambda x: encoder(torch.zeros_like(x))) if blind else encoder
        )
        model.replay_buffer.rng = np.random.default_rng(1)
        torch.manual_seed(1)
        first = _image_loss(model, held_out)
        for _ in range(100):
            model.train_step()
        assert first > 4 * mean_frame  # the untrained decoder is far off
        return _image_loss(model, held_out)

    seeing, blind = train(blind=False), train(blind=True)
    assert blind > 0.97 * mean_frame, (blind, mean_frame)
    assert seeing < 0.9 * mean_frame, (seeing, mean_frame)  # measured 26.3 against 38.2 (0.69)
    assert seeing < 0.8 * blind, (seeing, blind)  # measured 26.3 against 41.4


def test_pixel_reach_chance_levels_are_far_below_the_threshold():
    levels = PixelReach().chance_return(episodes=1000)
    assert max(levels["random"], levels["left"], levels["stay"], levels["right"]) < 3.5
    assert levels["best"] > 17.5 > REACH_THRESHOLD


@pytest.mark.slow
def test_small_cnn_learns_pixel_reach():
    """About 15 CPU minutes: 8,000 env steps, one 16 x 16 update per env step after the prefill."""
    torch.set_num_threads(1)
    model = DreamerV3(
        "CnnPolicy",
        Monitor(PixelReach()),
        seed=0,
        size="debug",
        batch_size=16,
        batch_length=16,
        prefill=500,
        train_ratio=256,
        actor_lr=3e-4,
        **TINY_CNN,
    )
    eval_env = Monitor(PixelReach())
    stop = StopOnConsecutiveEvals(REACH_THRESHOLD + 2, n_evals=2)
    evals = EvalCallback(eval_env, eval_freq=1000, n_eval_episodes=20, callback_after_eval=stop,
                         deterministic=False)
    model.learn(8_000, callback=evals)
    mean, _ = evaluate_policy(model, eval_env, n_eval_episodes=40, deterministic=False)
    assert mean >= REACH_THRESHOLD, f"mean return {mean:.1f} after {model.num_timesteps} env steps"
