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
    "Predictions", "predict_batch", "actor_choice", "open_loop", "action_probe", "steer_probe",
    "latent_probe",
    "LATENT_QUANTITIES", "MAX_OFFSET", "linear_readout", "r2", "image_strip", "summary",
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
def actor_choice(agent, batch: dict[str, torch.Tensor]) -> dict[str, float]:
    """How much the actor's choice depends on the state, over the posterior of every replayed step.

    Returns ``state_info`` (I(S; A) in nats: the entropy of the actor's mean action distribution
    over the batch's B x T posterior states minus its mean entropy; 0 when the actor picks the
    same distribution from every state, :func:`dreamer_plugin.behavior.actor_state_info`) and
    ``entropy`` (the mean). Discrete actions only.
    """
    from .behavior import actor_state_info

    wm, actor = agent.policy.wm, agent.policy.ac.actor
    if not actor.discrete:
        raise ValueError("actor_choice needs a Discrete action space")
    with _Eval(agent.policy):
        embed = wm.encode(wm.images(batch), wm.vectors(batch))
        post, _ = wm.rssm.observe(embed, _prev_action(batch), batch["is_first"])
        feat = wm.ac_feature(post)
        dist = actor.dist(feat.reshape(1, -1, feat.shape[-1]))
        return {"state_info": float(actor_state_info(dist, True)), "entropy": float(dist.entropy().mean())}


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


#: What the reward depends on and a single frame shows only in part: the ``info`` keys that
#: :func:`latent_probe` reads out of the model state (position on the path, heading, speed).
LATENT_QUANTITIES = ("lateral_offset", "heading_error", "speed_kmh", "v_perp")

#: Frames further than this from the path (m) are left out of the readouts: off the road.
MAX_OFFSET = 2.0


def _ridge_fit(x: np.ndarray, y: np.ndarray, alpha: float) -> tuple[np.ndarray, ...]:
    """Ridge regression on standardised inputs: (mean, scale, weights, intercept).

    Each input's scale is at least a tenth of the inputs' mean spread: a ReLU unit or a latent
    class that the fitted rows barely use would otherwise be divided by its tiny spread, and any
    larger value of it later would become an arbitrarily large prediction.
    """
    mu, sd = x.mean(0), x.std(0)
    sd = np.maximum(sd, 0.1 * sd.mean() + 1e-12)
    z = (x - mu) / sd
    w = np.linalg.solve(z.T @ z + alpha * np.eye(z.shape[1]), z.T @ (y - y.mean(0)))
    return mu, sd, w, y.mean(0)


def _ridge_predict(fit: tuple[np.ndarray, ...], x: np.ndarray) -> np.ndarray:
    mu, sd, w, b = fit
    return ((x - mu) / sd) @ w + b


def r2(y: np.ndarray, pred: np.ndarray) -> np.ndarray:
    """Coefficient of determination per column (1 = exact, 0 = no better than the mean)."""
    ss = ((y - y.mean(0)) ** 2).sum(0)
    return 1.0 - ((y - pred) ** 2).sum(0) / np.maximum(ss, 1e-12)


#: The ridge strengths :func:`linear_readout` chooses from (on standardised inputs).
READOUT_ALPHAS = (1.0, 10.0, 100.0, 1000.0, 10000.0)


def linear_readout(x_tr: np.ndarray, y_tr: np.ndarray, alphas=READOUT_ALPHAS):
    """A ridge readout of ``y`` from ``x``, its strength chosen on the second half of the rows.

    Returns a function from inputs (n, d) to predictions (n, k). Rows are taken in order, so
    pass them grouped by episode: the strength is then chosen on episodes the fit did not see.
    """
    fit = _readout(x_tr, y_tr, alphas)
    return lambda x: _ridge_predict(fit, x)


def _readout(x_tr, y_tr, alphas) -> tuple[np.ndarray, ...]:
    """A ridge fit whose strength is chosen on a held-out half of the training rows."""
    n = len(x_tr)
    half = n // 2
    best, best_alpha = -np.inf, alphas[0]
    for alpha in alphas:
        fit = _ridge_fit(x_tr[:half], y_tr[:half], alpha)
        score = r2(y_tr[half:], _ridge_predict(fit, x_tr[half:])).mean()
        if score > best:
            best, best_alpha = score, alpha
    return _ridge_fit(x_tr, y_tr, best_alpha)


@torch.no_grad()
def latent_probe(
    agent,
    make_env,
    seeds: list[int],
    max_steps: int = 60,
    explore: float = 0.1,
    hold: int = 5,
    horizons: tuple[int, ...] = (1, 2, 4, 8),
    quantities: tuple[str, ...] = LATENT_QUANTITIES,
    max_offset: float | None = MAX_OFFSET,
    rng_seed: int = 0,
) -> dict:
    """What the model state knows of the car's situation, and how well the prior predicts it.

    The reward's terms are set by where the car is on its path and how fast it moves; an actor
    can only steer back to the path if the latent carries the offset and the heading, and only
    learn to if the prior predicts how they change under its actions. This drives one episode per
    seed (``make_env()``) for up to ``max_steps`` steps, filtering each frame as deterministic
    acting does (the posterior's mode); the action is the actor's sample, except that with
    probability ``explore`` per step a uniformly random action starts and is held for ``hold``
    steps (so that the episodes hold more than one behaviour). Each step records the posterior
    feature, the encoder's embedding of the frame alone, and the ``info`` values of
    ``quantities`` that came with the frame. Frames
    more than ``max_offset`` metres from the path (off the road, where lane keeping is already
    lost and the offset grows without bound) are left out of the readouts; None keeps them.

    Linear (ridge) readouts of the quantities are fitted on the even-indexed episodes and scored
    on the odd ones (R^2, 1 = exact, 0 = the mean): from the posterior feature, from the
    embedding (what one frame shows: no speed), and open loop: from each step the prior rolls
    forward under the logged actions and the posterior's readout is applied to its feature after
    each of ``horizons`` steps, against the quantities the env then reported.

    Returns:
        ``{"samples": {"train": n, "test": n}, "posterior": {q: r2}, "embed": {q: r2},
        "open_loop": {h: {q: r2}}, "std": {q: spread of q over the test rows}}``.
    """
    wm, ac = agent.policy.wm, agent.policy.ac
    n_act = int(agent.action_space.n)
    eye = torch.eye(n_act, device=agent.device)
    rng = np.random.default_rng(rng_seed)
    episodes = []
    with _Eval(agent.policy):
        for seed in seeds:
            env = make_env()
            obs, _ = env.reset(seed=seed)
            state, prev = wm.rssm.initial(1), torch.zeros(1, n_act, device=agent.device)
            steps, held, held_for = [], None, 0
            for t in range(max_steps):
                batch = agent._obs_to_batch(agent._prepare_obs(obs)[0])
                embed = wm.encode(wm.images(batch), wm.vectors(batch))[:, 0]
                first = torch.tensor([t == 0], device=agent.device)
                state, _ = wm.rssm.obs_step(state, prev, embed, first, sample=False)
                if held_for == 0 and rng.random() < explore:
                    held, held_for = int(rng.integers(n_act)), hold
                if held_for > 0:
                    action, held_for = held, held_for - 1
                else:
                    dist = ac.actor.dist(wm.ac_feature(state))
                    action = int(ac.actor.to_vector(ac.actor.sample(dist)).argmax(-1))
                obs, _, term, trunc, info = env.step(action)
                # the quantities describe the frame the step returns: they label the next posterior
                steps.append({"state": state, "feat": state.feat()[0].float().cpu().numpy(),
                              "embed": embed[0].float().cpu().numpy(),
                              "action": action})
                if t + 1 < max_steps and not (term or trunc):
                    steps[-1]["next_q"] = np.array([float(info[q]) for q in quantities])
                else:
                    steps[-1]["next_q"] = None
                prev = eye[action][None]
                if term or trunc:
                    break
            env.close()
            episodes.append(steps)

    lat = quantities.index("lateral_offset") if "lateral_offset" in quantities else None

    def labelled(step) -> bool:
        q = step["next_q"]
        return q is not None and (max_offset is None or lat is None or abs(q[lat]) <= max_offset)

    def rows(eps):
        """(feature, embedding, quantities) of each labelled step.

        Step t's posterior filtered frame t, which step t - 1's info describes.
        """
        f, e, q, where = [], [], [], []
        for k, steps in enumerate(eps):
            for t in range(1, len(steps)):
                if labelled(steps[t - 1]):
                    f.append(steps[t]["feat"])
                    e.append(steps[t]["embed"])
                    q.append(steps[t - 1]["next_q"])
                    where.append((k, t))
        return np.array(f), np.array(e), np.array(q), where

    train, test = episodes[0::2], episodes[1::2]
    f_tr, e_tr, q_tr, _ = rows(train)
    f_te, e_te, q_te, where = rows(test)
    if len(f_tr) < 8 or len(f_te) < 8:
        raise ValueError(
            f"latent_probe: {len(f_tr)} training and {len(f_te)} test steps; give more seeds or max_steps"
        )
    fit_f = _readout(f_tr, q_tr, READOUT_ALPHAS)
    fit_e = _readout(e_tr, q_tr, READOUT_ALPHAS)
    named = lambda values: {q: float(v) for q, v in zip(quantities, values, strict=True)}  # noqa: E731
    out = {
        "samples": {"train": len(f_tr), "test": len(f_te)},
        "posterior": named(r2(q_te, _ridge_predict(fit_f, f_te))),
        "embed": named(r2(q_te, _ridge_predict(fit_e, e_te))),
        "std": named(q_te.std(0)),
        "open_loop": {},
    }
    with _Eval(agent.policy):
        for h in horizons:
            feats, labels = [], []
            for k, t in where:
                steps = test[k]
                if t + h - 1 >= len(steps) or not labelled(steps[t + h - 1]):  # frame t + h not seen
                    continue
                s = steps[t]["state"]
                for j in range(h):
                    s = wm.rssm.img_step(s, eye[steps[t + j]["action"]][None], sample=False)
                feats.append(s.feat()[0].float().cpu().numpy())
                labels.append(steps[t + h - 1]["next_q"])
            if len(feats) >= 8:
                pred = _ridge_predict(fit_f, np.array(feats))
                out["open_loop"][str(h)] = named(r2(np.array(labels), pred))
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
