"""Actor, critic, slow critic, lambda-returns and return normalisation (DreamerV3 behaviour learning)."""

from __future__ import annotations

import copy
from typing import Any

import torch
from gymnasium import spaces
from torch import nn

from .config import DreamerConfig
from .nets import MLP, TwoHot, sample_index, unimix_logits
from .rssm import State

__all__ = ["lambda_returns", "ReturnNorm", "Actor", "Critic", "ActorCritic", "actor_state_info"]


def lambda_returns(reward: torch.Tensor, value: torch.Tensor, disc: torch.Tensor, lam: float) -> torch.Tensor:
    """TD(lambda) returns of an imagined trajectory.

    R_t = r_{t+1} + disc_{t+1} ((1 - lam) v_{t+1} + lam R_{t+1}), R_H = v_H.

    Args:
        reward: Rewards r_1 ... r_H of the steps into states 1..H, (H, ...).
        value: Values v_0 ... v_H, (H + 1, ...).
        disc: Discounted continuation disc_1 ... disc_H (discount times continue flag), (H, ...).
        lam: Lambda.

    Returns:
        Returns R_0 ... R_{H-1}, (H, ...).
    """
    H = reward.shape[0]
    interm = reward + disc * value[1:] * (1.0 - lam)
    out = [value[-1]]
    for t in reversed(range(H)):
        out.append(interm[t] + disc[t] * lam * out[-1])
    return torch.stack(out[::-1][:-1])


class ReturnNorm(nn.Module):
    """Percentile return normaliser: EMA of the 5th and 95th percentiles, scale max(1, high - low).

    Args:
        decay: EMA decay per update.
        low: Lower percentile (percent).
        high: Upper percentile (percent).
        max_inv: Smallest allowed scale (the S in max(1, S) is ``high - low``).
    """

    def __init__(
        self, decay: float = 0.99, low: float = 5.0, high: float = 95.0, max_inv: float = 1.0
    ) -> None:
        super().__init__()
        self.decay, self.qlow, self.qhigh, self.max_inv = decay, low / 100.0, high / 100.0, max_inv
        self.register_buffer("low", torch.zeros(()))
        self.register_buffer("high", torch.zeros(()))

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Update the percentile EMAs with a batch of returns."""
        x = x.detach().float().flatten()
        lo, hi = torch.quantile(x, torch.tensor([self.qlow, self.qhigh], device=x.device))
        self.low.mul_(self.decay).add_((1 - self.decay) * lo)
        self.high.mul_(self.decay).add_((1 - self.decay) * hi)

    def stats(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Offset (low percentile) and scale max(max_inv, high - low)."""
        return self.low.clone(), torch.clamp(self.high - self.low, min=self.max_inv)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Update with ``x`` and return (offset, scale)."""
        self.update(x)
        return self.stats()


class Actor(nn.Module):
    """Policy head: categorical with unimix for Discrete, bounded normal (tanh mean, bounded std) for Box.

    Args:
        feat_dim: Input feature size.
        act_space: Action space.
        cfg: Configuration.
    """

    def __init__(self, feat_dim: int, act_space: spaces.Space, cfg: DreamerConfig) -> None:
        super().__init__()
        self.discrete = isinstance(act_space, spaces.Discrete)
        self.act_dim = int(act_space.n) if self.discrete else int(act_space.shape[0])
        out = self.act_dim if self.discrete else 2 * self.act_dim
        self.net = MLP(feat_dim, out, cfg.head_layers, cfg.units)
        self.unimix, self.min_std, self.max_std = cfg.unimix, cfg.actor_min_std, cfg.actor_max_std

    def dist(self, feat: torch.Tensor) -> torch.distributions.Distribution:
        """Action distribution; for Discrete, samples are indices (convert with :meth:`to_vector`)."""
        return self.dist_from_out(self.net(feat))

    def dist_from_out(self, out: torch.Tensor) -> torch.distributions.Distribution:
        """Action distribution from the network's raw output ``self.net(feat)``."""
        out = out.float()  # distributions stay float32 under bf16 autocast
        if self.discrete:
            return torch.distributions.Categorical(logits=unimix_logits(out, self.unimix))
        mean, std = out.chunk(2, -1)
        std = (self.max_std - self.min_std) * torch.sigmoid(std + 2.0) + self.min_std
        return torch.distributions.Independent(torch.distributions.Normal(torch.tanh(mean), std), 1)

    def to_vector(self, sample: torch.Tensor) -> torch.Tensor:
        """Action as the model's input vector (one-hot for Discrete)."""
        if self.discrete:
            return nn.functional.one_hot(sample, self.act_dim).float()
        return sample

    def sample(self, dist: torch.distributions.Distribution, reparam: bool = False) -> torch.Tensor:
        """Draw an action (index for Discrete; ``rsample`` for Box when ``reparam``)."""
        if self.discrete:
            return sample_index(dist.probs)
        return dist.rsample() if reparam else dist.sample()

    def mode(self, dist: torch.distributions.Distribution) -> torch.Tensor:
        """Most likely action (index for Discrete, mean for Box)."""
        if self.discrete:
            return dist.probs.argmax(-1)
        return dist.base_dist.mean


class Critic(nn.Module):
    """Two-hot symexp value head (zero-initialised output)."""

    def __init__(self, feat_dim: int, cfg: DreamerConfig) -> None:
        super().__init__()
        self.net = MLP(feat_dim, cfg.bins, cfg.head_layers, cfg.units, zero_out=True)

    def forward(self, feat: torch.Tensor) -> torch.Tensor:
        """Value logits (..., bins)."""
        return self.net(feat)


@torch.no_grad()
def actor_state_info(dist: torch.distributions.Distribution, discrete: bool) -> torch.Tensor:
    """How much the actor's choice depends on the state, in nats: I(S; A) over the start states.

    For a Categorical over the replayed start states (the first imagined step, ``dist`` of shape
    (H, N)): the entropy of the action distribution averaged over the N states minus the states'
    mean entropy. It is 0 for an actor that picks the same distribution from every state (a
    committed actor that ignores its input: docs/dreamer.md, "Camera driving check", item 10) and
    at most log N or log of the number of actions; the entropy alone cannot tell such an actor
    from one that commits to a different action per state. NaN for Box actions.
    """
    if not discrete:
        return torch.tensor(float("nan"))
    probs = dist.probs[0]  # (N, A): the replay's posterior states
    mean = probs.mean(0)
    h_mean = -(mean * torch.log(mean.clamp_min(1e-12))).sum()
    h_each = -(probs * torch.log(probs.clamp_min(1e-12))).sum(-1).mean()
    return (h_mean - h_each).clamp_min(0.0)


class ActorCritic(nn.Module):
    """Behaviour learning on imagined rollouts from replayed posterior states.

    Args:
        feat_dim: Size of the actor-critic input feature.
        act_space: Action space.
        cfg: Configuration.
    """

    def __init__(self, feat_dim: int, act_space: spaces.Space, cfg: DreamerConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.actor = Actor(feat_dim, act_space, cfg)
        self.critic = Critic(feat_dim, cfg)
        self.slow_critic = copy.deepcopy(self.critic).requires_grad_(False)
        self.retnorm = ReturnNorm(cfg.retnorm_decay, cfg.retnorm_low, cfg.retnorm_high, cfg.retnorm_max)
        self.twohot = TwoHot(cfg.bins)
        self.register_buffer("critic_updates", torch.zeros((), dtype=torch.long))
        grad = cfg.actor_grad_discrete if self.actor.discrete else cfg.actor_grad_continuous
        self.backprop = grad == "backprop"

    def imagine(
        self, wm, start: State, horizon: int
    ) -> tuple[State, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Roll the prior forward under the actor.

        The actor runs once per step, with gradients into its own parameters; the world model runs
        with gradients only when the actor learns by backpropagation (``actor_grad_* =
        "backprop"``). The returned actor outputs therefore serve the actor loss directly (no
        second actor pass over the same features).

        Returns:
            States (H + 1, N, ...), actor features (H + 1, N, F), actions (H + 1, N) as sampled
            (indices for Discrete, vectors for Box) and the actor's raw outputs (H + 1, N, O)
            (see :meth:`Actor.dist_from_out`).
        """
        states, feats, samples, outs = [start], [], [], []
        state = start
        for t in range(horizon + 1):
            with torch.set_grad_enabled(self.backprop):
                feat = wm.ac_feature(state)
            feats.append(feat)
            out = self.actor.net(feat.detach())
            outs.append(out)
            dist = self.actor.dist_from_out(out)
            sample = self.actor.sample(dist, reparam=self.backprop)
            samples.append(sample)
            if t == horizon:
                break
            with torch.set_grad_enabled(self.backprop):
                vec = self.actor.to_vector(sample)
                if not self.actor.discrete:  # as DreamerV3: scale actions beyond [-1, 1] back into it
                    vec = vec / torch.clamp(vec.abs(), min=1.0).detach()
                if self.backprop and self.actor.discrete:
                    probs = dist.probs
                    vec = vec + probs - probs.detach()
                state = wm.rssm.img_step(state, vec)
            states.append(state)
        traj = State(
            torch.stack([s.deter for s in states]),
            torch.stack([s.stoch for s in states]),
            torch.stack([s.logits for s in states]),
        )
        return traj, torch.stack(feats), torch.stack(samples), torch.stack(outs)

    def loss(
        self, wm, start: State, is_terminal: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, dict[str, Any]]:
        """Actor and critic losses from imagined rollouts of horizon ``cfg.imag_horizon``.

        The actor, the critic and the slow critic each run once over the imagined features. The
        lambda-returns bootstrap from the critic that ``cfg.return_bootstrap`` names (``"critic"``:
        the live critic, as DreamerV3 2023; ``"slow"``: the slow target critic V^-, as the paper);
        the actor's baseline is that same critic's value.

        Args:
            wm: The world model.
            start: Posterior start states (N, ...), detached.
            is_terminal: (N,) whether each start state is terminal.

        Returns:
            Actor loss, critic loss and metrics. Backpropagate each only into its own parameters.
        """
        cfg = self.cfg
        traj, feats, actions, actor_out = self.imagine(wm, start, cfg.imag_horizon)
        with torch.set_grad_enabled(self.backprop):
            model_feat = traj.feat()
            reward = wm.reward(model_feat[1:])
            cont = (wm.cont_head(model_feat[1:]).squeeze(-1) > 0).to(reward.dtype)  # Bernoulli mode
        cont0 = (1.0 - is_terminal.to(reward.dtype))[None]
        weight = (torch.cumprod(cfg.discount * torch.cat([cont0, cont], 0), 0) / cfg.discount).detach()
        # the critic's logits train the critic (on detached features); with REINFORCE the value
        # needs no graph, so the same pass gives it: one critic and one slow-critic pass in all
        critic_logits = self.critic(feats.detach())
        slow_boot = cfg.return_bootstrap == "slow"
        if self.backprop:
            # the backprop actor differentiates the bootstrap through the imagined features; that
            # graph is freed by the actor's backward, so the critic's own loss keeps its own pass
            boot = self.twohot.mean((self.slow_critic if slow_boot else self.critic)(feats))
            if slow_boot:
                slow = boot.detach()
            else:
                with torch.no_grad():
                    slow = self.twohot.mean(self.slow_critic(feats))
        else:
            with torch.no_grad():
                slow = self.twohot.mean(self.slow_critic(feats))
            boot = slow if slow_boot else self.twohot.mean(critic_logits.detach())
        ret = lambda_returns(reward, boot, cfg.discount * cont, cfg.return_lambda)
        offset, scale = self.retnorm(ret)
        adv = (ret - boot[:-1]) / scale
        dist = self.actor.dist_from_out(actor_out[:-1])
        ent = dist.entropy()
        if self.backprop:
            actor_loss = -adv
        else:
            actor_loss = -dist.log_prob(actions[:-1].detach()) * adv.detach()
        actor_loss = ((actor_loss - cfg.actor_entropy * ent) * weight[:-1]).mean()
        logits = critic_logits[:-1]
        critic_loss = -self.twohot.log_prob(logits, ret.detach()) - cfg.slowreg_scale * self.twohot.log_prob(
            logits, slow[:-1]
        )
        critic_loss = (critic_loss * weight[:-1]).mean()
        metrics = {
            "loss_actor": actor_loss.detach(),
            "loss_critic": critic_loss.detach(),
            "actor_entropy": ent.mean().detach(),
            "actor_state_info": actor_state_info(dist, self.actor.discrete),
            "imag_return": ret.mean().detach(),
            "imag_reward": reward.mean().detach(),
            "value": self.twohot.mean(critic_logits.detach()).mean(),
            "slow_value": slow.mean(),
            "retnorm_scale": scale,
            "retnorm_offset": offset,
            "imag_cont": cont.mean().detach(),
        }
        return actor_loss, critic_loss, metrics

    @torch.no_grad()
    def update_slow(self) -> None:
        """Move the slow critic toward the critic (EMA, fraction ``slow_critic_fraction``)."""
        self.critic_updates += 1
        if int(self.critic_updates) % self.cfg.slow_critic_every:
            return
        f = self.cfg.slow_critic_fraction
        for slow, fast in zip(self.slow_critic.parameters(), self.critic.parameters(), strict=True):
            slow.mul_(1 - f).add_(f * fast)
