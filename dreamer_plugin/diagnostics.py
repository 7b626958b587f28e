"""What a world model sees and predicts: the pictures that diagnose learning from pixels.

DreamerV3 on pixels is diagnosed by looking (Hafner et al. show the same three views): the
decoder's reconstruction of replayed frames next to the frames, open-loop imagination (the
posterior filters the first ``context`` frames, then the prior rolls forward under the logged
actions and is decoded) next to what really happened, and the reward head's prediction next to
the reward the env paid. Every function takes an agent and a replay batch and returns arrays;
:func:`image_strip` lays frames out for a PNG. ``examples/dreamer_diagnostics.py`` draws them for
a run directory's checkpoint.

All functions run without gradients and leave the agent's training mode as they found it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

__all__ = [
    "Predictions", "predict_batch", "open_loop", "action_probe", "steer_probe", "image_strip", "summary",
]


@dataclass(frozen=True)
class Predictions:
    """The world model's view of one replay batch (B sequences of T steps).

    Attributes:
        frames: The replayed camera frames, uint8 (B, T, H, W, C); None without an image key.
        recon: The decoder's reconstruction of each frame from its posterior state, same shape.
        reward: The reward the env paid on arriving at each step (B, T).
        reward_pred: The reward head's mean from each posterior state (B, T).
        cont: Whether the episode continues after each step (B, T), 1 - is_terminal.
        cont_pred: The continue head's probability (B, T).
    """

    frames: np.ndarray | None
    recon: np.ndarray | None
    reward: np.ndarray
    reward_pred: np.ndarray
    cont: np.ndarray
    cont_pred: np.ndarray


def _to_uint8(centred: torch.Tensor) -> np.ndarray:
    """Decoder output in [-0.5, 0.5], (..., C, H, W) -> uint8 (..., H, W, C)."""
    x = ((centred.float() + 0.5).clamp(0.0, 1.0) * 255.0).round().to(torch.uint8)
    return x.movedim(-3, -1).cpu().numpy()


def _frames(wm, batch: dict[str, torch.Tensor]) -> np.ndarray | None:
    images = wm.images(batch, wm.dec_layout)
    return None if images is None else _to_uint8(images - 0.5)


def _decode(wm, feat: torch.Tensor) -> np.ndarray | None:
    """Decode (B, T, F) features to uint8 frames (B, T, H, W, C), or None without an image decoder."""
    if wm.cnn_dec is None:
        return None
    B, T = feat.shape[:2]
    pred = wm.cnn_dec(feat.reshape(B * T, -1)).float()
    return _to_uint8(pred.reshape(B, T, *pred.shape[1:]))


def _prev_action(batch: dict[str, torch.Tensor]) -> torch.Tensor:
    action, is_first = batch["action"], batch["is_first"]
    prev = torch.cat([torch.zeros_like(action[:, :1]), action[:, :-1]], 1)
    return prev * (~is_first)[..., None].to(action.dtype)


class _Eval:
    """Evaluation mode for the duration of a block, restoring the mode it found."""

    def __init__(self, module: torch.nn.Module) -> None:
        self.module, self.mode = module, module.training

    def __enter__(self) -> None:
        self.module.train(False)

    def __exit__(self, *exc) -> None:
        self.module.train(self.mode)


def sample_batch(agent, batch_size: int, batch_length: int) -> dict[str, torch.Tensor]:
    """A replay batch of the agent's own buffer, on its device."""
    return agent._batch_to_device(agent.replay_buffer.sample(batch_size, batch_length))


@torch.no_grad()
def predict_batch(agent, batch: dict[str, torch.Tensor]) -> Predictions:
    """Reconstructions, reward and continue predictions from the posterior of every step."""
    wm = agent.policy.wm
    with _Eval(agent.policy):
        embed = wm.encode(wm.images(batch), wm.vectors(batch))
        post, _ = wm.rssm.observe(embed, _prev_action(batch), batch["is_first"])
        feat = post.feat()
        return Predictions(
            frames=_frames(wm, batch),
            recon=_decode(wm, feat),
            reward=batch["reward"].float().cpu().numpy(),
            reward_pred=wm.reward(feat).float().cpu().numpy(),
            cont=(1.0 - batch["is_terminal"].float()).cpu().numpy(),
            cont_pred=wm.cont(feat).float().cpu().numpy(),
        )


@torch.no_grad()
def open_loop(
    agent, batch: dict[str, torch.Tensor], context: int = 5
) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray, np.ndarray]:
    """Open-loop prediction: filter ``context`` steps, then imagine the rest under the logged actions.

    Returns:
        The real frames (B, T, H, W, C) and the model's frames (the reconstruction for the first
        ``context`` steps, the decoded prior after), then the real and the imagined rewards (B, T)
        (the posterior's reward prediction for the context steps). Sequences that start a new
        episode after the context are still imagined straight through: the model is not told.
    """
    wm = agent.policy.wm
    T = batch["is_first"].shape[1]
    if not 0 < context < T:
        raise ValueError(f"context must be in 1..{T - 1} (the batch has {T} steps), got {context}")
    with _Eval(agent.policy):
        embed = wm.encode(wm.images(batch), wm.vectors(batch))
        prev = _prev_action(batch)
        post, _ = wm.rssm.observe(embed[:, :context], prev[:, :context], batch["is_first"][:, :context])
        state = post.map(lambda x: x[:, -1])
        feats = [post.feat()]
        imagined = []
        for t in range(context, T):
            state = wm.rssm.img_step(state, batch["action"][:, t - 1], sample=False)
            imagined.append(state.feat())
        feat = torch.cat([feats[0], torch.stack(imagined, 1)], 1)
        return (
            _frames(wm, batch),
            _decode(wm, feat),
            batch["reward"].float().cpu().numpy(),
            wm.reward(feat).float().cpu().numpy(),
        )


@torch.no_grad()
def action_probe(
    agent,
    batch: dict[str, torch.Tensor],
    actions: dict[str, np.ndarray | torch.Tensor],
    context: int = 8,
    horizon: int = 15,
) -> dict[str, dict[str, float]]:
    """What the world model expects of holding one action: imagined reward sums and end values.

    From the posterior after ``context`` replayed steps, the prior rolls ``horizon`` steps forward
    under each action held fixed (the same start states for every action: the posterior is
    sampled once, as in training; the imagined steps take the prior's mode). A model that has
    learned what an action does gives it a different future: if full throttle and full brake
    imagine the same rewards, the actor has nothing to learn from (docs/dreamer.md, "Camera
    driving check").

    Args:
        agent: a DreamerV3 (or variant) with a world model and critic.
        batch: a replay batch (:func:`sample_batch`) of more than ``context`` steps.
        actions: name -> the model's action vector (one-hot for a Discrete space), shape (A,).
        context: filtered steps before the probe starts.
        horizon: imagined steps per action.

    Returns:
        name -> ``reward_sum`` (the mean over the batch of the summed imagined rewards),
        ``reward_sum_std`` (their spread over the batch's start states), ``cont`` (the mean
        continuation probability at the end) and ``value_end`` (the critic's mean value there).
    """
    wm, ac = agent.policy.wm, agent.policy.ac
    T = batch["is_first"].shape[1]
    if not 0 < context <= T:
        raise ValueError(f"context must be in 1..{T} (the batch has {T} steps), got {context}")
    out: dict[str, dict[str, float]] = {}
    with _Eval(agent.policy):
        embed = wm.encode(wm.images(batch), wm.vectors(batch))
        post, _ = wm.rssm.observe(
            embed[:, :context], _prev_action(batch)[:, :context], batch["is_first"][:, :context]
        )
        start = post.map(lambda x: x[:, -1])
        B = batch["is_first"].shape[0]
        for name, vec in actions.items():
            act = torch.as_tensor(vec, dtype=batch["action"].dtype, device=batch["action"].device)
            act = act.expand(B, *act.shape)
            state, rewards = start, []
            for _ in range(horizon):
                state = wm.rssm.img_step(state, act, sample=False)
                rewards.append(wm.reward(state.feat()).float())
            total = torch.stack(rewards, 0).sum(0)
            value = ac.twohot.mean(ac.critic(wm.ac_feature(state))).float()
            out[name] = {
                "reward_sum": float(total.mean()),
                "reward_sum_std": float(total.std()) if B > 1 else 0.0,
                "cont": float(wm.cont(state.feat()).float().mean()),
                "value_end": float(value.mean()),
            }
    return out


@torch.no_grad()
def steer_probe(
    agent,
    make_env,
    seeds: list[int],
    warm_action: int,
    actions: dict[str, int],
    warm_steps: int = 6,
    horizon: int = 8,
    make_reward_env=None,
) -> list[dict[str, float]]:
    """Does the world model know which way to steer? Imagined against real rewards, per start state.

    For each seed the env (``make_env()``, a fresh one per rollout, so that a seed's rollouts are
    the same up to the probe) is reset and driven ``warm_steps`` steps under ``warm_action``,
    the world model filtering the frames as it does when it acts. From the posterior there, the
    prior rolls ``horizon`` steps under each probe action held fixed (its mode), summing the reward
    head's means; the env is reset with the same seed, driven the same warm-up and then holds the
    same action, summing what it pays (to the episode's end, if that comes first). A model that
    knows steering ranks the actions as the env does at each start: which way to steer depends on
    where the car is (its ``lateral_offset``, positive left of the path, and ``heading_error``).

    Args:
        agent: a DreamerV3 (or variant) on a Discrete action space.
        make_env: a function returning a new env of the agent's observation space.
        seeds: the reset seeds of the start states (the env's start noise sets the offsets).
        warm_action: the env action of the warm-up (for example half throttle, straight).
        actions: name -> env action index of each probe action.
        warm_steps: warm-up steps before the probe.
        horizon: steps each action is held.
        make_reward_env: the env of the real sums (default ``make_env``). The reward does not
            depend on the observation, so on the camera pass the same env with the state
            vector: the same sums from the same seeds at a third of the CPU (no frame rendered
            in the five rollouts per start, the only ones whose frames nobody reads).

    Returns:
        One dict per seed: ``lateral_offset`` and ``heading_error`` after the warm-up, then
        ``model/<name>`` and ``env/<name>`` reward sums.
    """
    wm = agent.policy.wm
    n_act = int(agent.action_space.n)
    eye = torch.eye(n_act, device=agent.device)

    def warm(env, seed):
        """Reset with ``seed`` and drive the warm-up: the frames seen, the last info, whether it ended."""
        frames, info, done = [env.reset(seed=seed)[0]], {}, False
        for _ in range(warm_steps):
            obs, _, term, trunc, info = env.step(warm_action)
            frames.append(obs)
            done = done or term or trunc
        return frames, info, done

    out = []
    with _Eval(agent.policy):
        for seed in seeds:
            env = make_env()
            frames, info, done = warm(env, seed)
            env.close()
            if done:  # the warm-up ended the episode: no start state to probe
                continue
            state = wm.rssm.initial(1)
            prev = torch.zeros(1, n_act, device=agent.device)
            for i, o in enumerate(frames):  # filter the reset frame and the warm-up, as acting does
                batch = agent._obs_to_batch(agent._prepare_obs(o)[0])  # predict's own preprocessing
                embed = wm.encode(wm.images(batch), wm.vectors(batch))[:, 0]
                is_first = torch.tensor([i == 0], device=agent.device)
                state, _ = wm.rssm.obs_step(state, prev, embed, is_first, sample=False)
                prev = eye[warm_action][None]
            row = {"seed": seed, "lateral_offset": float(info["lateral_offset"]),
                   "heading_error": float(info["heading_error"])}
            for name, a in actions.items():
                s, total = state, 0.0
                for _ in range(horizon):
                    s = wm.rssm.img_step(s, eye[a][None], sample=False)
                    total += float(wm.reward(s.feat()).float())
                row[f"model/{name}"] = total
                env = (make_reward_env or make_env)()
                warm(env, seed)
                total = 0.0
                for _ in range(horizon):
                    _, r, term, trunc, _ = env.step(a)
                    total += float(r)
                    if term or trunc:
                        break
                env.close()
                row[f"env/{name}"] = total
            out.append(row)
    return out


def image_strip(rows: list[np.ndarray], every: int = 1, gap: int = 2) -> np.ndarray:
    """Lay out rows of frames ((T, H, W, C) each) as one uint8 image, every ``every``-th frame."""
    rows = [r[::every] for r in rows]
    n = max(len(r) for r in rows)
    h, w, c = rows[0].shape[1:]
    out = np.full((len(rows) * (h + gap) - gap, n * (w + gap) - gap, c), 255, np.uint8)
    for i, row in enumerate(rows):
        for j, frame in enumerate(row):
            out[i * (h + gap) : i * (h + gap) + h, j * (w + gap) : j * (w + gap) + w] = frame
    return out


def summary(pred: Predictions) -> dict[str, float]:
    """Scalar read-outs of :func:`predict_batch`: reconstruction error, reward fit, continue fit.

    ``recon_mse`` is per pixel and channel on [0, 1]; ``mean_frame_mse`` is the error of always
    predicting the batch's mean frame, the level a decoder that ignores its input reaches.
    ``reward_corr`` is the Pearson correlation of predicted and real rewards (nan if constant).
    """
    out: dict[str, float] = {}
    if pred.frames is not None:
        real = pred.frames.astype(np.float64) / 255.0
        rec = pred.recon.astype(np.float64) / 255.0
        out["recon_mse"] = float(((rec - real) ** 2).mean())
        out["mean_frame_mse"] = float(((real - real.mean((0, 1), keepdims=True)) ** 2).mean())
    r, rp = pred.reward.ravel(), pred.reward_pred.ravel()
    out["reward_mae"] = float(np.abs(rp - r).mean())
    out["reward_corr"] = float(np.corrcoef(r, rp)[0, 1]) if r.std() > 0 and rp.std() > 0 else float("nan")
    out["reward_mean"] = float(r.mean())
    out["reward_pred_mean"] = float(rp.mean())
    out["cont_brier"] = float(((pred.cont_pred - pred.cont) ** 2).mean())
    return out
