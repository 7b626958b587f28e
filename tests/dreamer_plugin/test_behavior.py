import math

import numpy as np
import pytest
import torch

from dreamer_plugin.behavior import ReturnNorm, lambda_returns


def test_lambda_returns_hand_computed():
    reward = torch.tensor([[1.0], [2.0]])  # r_1, r_2
    value = torch.tensor([[0.5], [1.0], [3.0]])  # v_0, v_1, v_2
    disc = torch.tensor([[0.9], [0.8]])  # disc_1, disc_2
    ret = lambda_returns(reward, value, disc, lam=0.5)
    # R_1 = 2 + 0.8 (0.5 * 3 + 0.5 * 3) = 4.4 ; R_0 = 1 + 0.9 (0.5 * 1 + 0.5 * 4.4) = 3.43
    assert torch.allclose(ret[:, 0], torch.tensor([3.43, 4.4]))


def test_lambda_returns_limits():
    torch.manual_seed(0)
    r, v, d = torch.rand(5, 3), torch.rand(6, 3), torch.rand(5, 3)
    # lambda = 0: one-step TD targets
    assert torch.allclose(lambda_returns(r, v, d, 0.0), r + d * v[1:])
    # lambda = 1: discounted Monte-Carlo return bootstrapped with v_H
    mc = v[-1].clone()
    outs = []
    for t in reversed(range(5)):
        mc = r[t] + d[t] * mc
        outs.append(mc)
    assert torch.allclose(lambda_returns(r, v, d, 1.0), torch.stack(outs[::-1]))


def test_return_normalisation_percentiles_and_floor():
    rn = ReturnNorm(decay=0.99, low=5.0, high=95.0, max_inv=1.0)
    x = torch.arange(101.0)  # 5th percentile 5, 95th 95
    offset, scale = rn(x)
    assert np.isclose(offset.item(), 0.01 * 5.0)
    assert np.isclose(scale.item(), 0.01 * 90.0) or np.isclose(scale.item(), 1.0)
    assert scale.item() == 1.0  # 0.9 < 1: the floor max(1, S) applies
    for _ in range(2000):
        offset, scale = rn(x)
    assert np.isclose(offset.item(), 5.0, rtol=1e-3)
    assert np.isclose(scale.item(), 90.0, rtol=1e-3)
    # small returns are not blown up
    rn2 = ReturnNorm()
    for _ in range(2000):
        _, s = rn2(torch.linspace(0, 0.1, 50))
    assert s.item() == 1.0


# ----------------------------------------------------------------------------- one pass per network
def _reference_loss(ac, wm, start, is_terminal, boot_net):
    """The loss as computed before the one-pass change: actor and critic evaluated twice.

    ``boot_net`` is the critic whose mean the lambda-returns bootstrap from (and the baseline is).
    """
    from dreamer_plugin.rssm import State

    cfg = ac.cfg
    with torch.set_grad_enabled(ac.backprop):
        states, feats, samples = [start], [], []
        state = start
        for t in range(cfg.imag_horizon + 1):
            feat = wm.ac_feature(state)
            feats.append(feat)
            dist = ac.actor.dist(feat.detach())
            sample = ac.actor.sample(dist, reparam=ac.backprop)
            samples.append(sample)
            if t == cfg.imag_horizon:
                break
            vec = ac.actor.to_vector(sample)
            if not ac.actor.discrete:
                vec = vec / torch.clamp(vec.abs(), min=1.0).detach()
            state = wm.rssm.img_step(state, vec)
            states.append(state)
        traj = State(*(torch.stack([getattr(s, k) for s in states]) for k in ("deter", "stoch", "logits")))
        feats, actions = torch.stack(feats), torch.stack(samples)
        model_feat = traj.feat()
        reward = wm.reward(model_feat[1:])
        cont = (wm.cont_head(model_feat[1:]).squeeze(-1) > 0).to(reward.dtype)
        cont_all = torch.cat([(1.0 - is_terminal.to(reward.dtype))[None], cont], 0)
        weight = torch.cumprod(cfg.discount * cont_all, 0) / cfg.discount
        value = ac.twohot.mean(boot_net(feats))
        ret = lambda_returns(reward, value, cfg.discount * cont, cfg.return_lambda)
    weight = weight.detach()
    _, scale = ac.retnorm(ret)
    adv = (ret - value[:-1]) / scale
    dist = ac.actor.dist(feats[:-1].detach())
    ent = dist.entropy()
    actor_loss = -adv if ac.backprop else -dist.log_prob(actions[:-1].detach()) * adv.detach()
    actor_loss = ((actor_loss - cfg.actor_entropy * ent) * weight[:-1]).mean()
    cfeat = feats[:-1].detach()
    logits = ac.critic(cfeat)
    with torch.no_grad():
        slow = ac.twohot.mean(ac.slow_critic(cfeat))
    critic_loss = -ac.twohot.log_prob(logits, ret.detach())
    critic_loss = critic_loss - cfg.slowreg_scale * ac.twohot.log_prob(logits, slow)
    return actor_loss, (critic_loss * weight[:-1]).mean()


def _grads(loss, params):
    return [g.clone() for g in torch.autograd.grad(loss, params, retain_graph=False, allow_unused=False)]


@pytest.mark.parametrize("bootstrap", ["critic", "slow"])
@pytest.mark.parametrize("discrete", [True, False])
def test_one_pass_loss_equals_the_two_pass_computation(discrete, bootstrap):
    from gymnasium import spaces

    from dreamer_plugin.behavior import ActorCritic
    from dreamer_plugin.config import make_config
    from dreamer_plugin.world_model import WorldModel

    torch.manual_seed(0)
    cfg = make_config("debug", deter=32, hidden=32, stoch=4, classes=4, units=32, imag_horizon=5,
                      return_bootstrap=bootstrap)
    obs_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
    act_space = spaces.Discrete(3) if discrete else spaces.Box(-1.0, 1.0, (2,), np.float32)
    wm = WorldModel(obs_space, act_space, cfg)
    ac = ActorCritic(wm.ac_feature_dim, act_space, cfg)
    with torch.no_grad():  # non-trivial values: the heads start at zero, the slow critic apart
        for head in (ac.critic.net.head, ac.slow_critic.net.head, wm.reward_head.head):
            head.weight.normal_(0.0, 0.3)
    B, T = 3, 4
    post, _ = wm.rssm.observe(torch.randn(B, T, wm.embed_dim), torch.zeros(B, T, wm.act_dim),
                              torch.zeros(B, T, dtype=torch.bool))
    start = post.detach().map(lambda x: x.reshape(B * T, *x.shape[2:]))
    terminal = torch.zeros(B * T, dtype=torch.bool)
    terminal[2] = True
    actor_p, critic_p = list(ac.actor.parameters()), list(ac.critic.parameters())
    boot_net = ac.slow_critic if bootstrap == "slow" else ac.critic
    results = []
    for fn in (
        lambda: ac.loss(wm, start, terminal)[:2],
        lambda: _reference_loss(ac, wm, start, terminal, boot_net),
    ):
        ac.retnorm.low.zero_()
        ac.retnorm.high.zero_()
        torch.manual_seed(1)  # the same imagined actions and latents
        a_loss, c_loss = fn()
        results.append((a_loss.detach(), c_loss.detach(), _grads(a_loss, actor_p), _grads(c_loss, critic_p)))
    (a1, c1, ga1, gc1), (a2, c2, ga2, gc2) = results
    assert torch.allclose(a1, a2, rtol=1e-6, atol=1e-7) and torch.allclose(c1, c2, rtol=1e-6, atol=1e-7)
    for g1, g2 in zip(ga1 + gc1, ga2 + gc2, strict=True):
        assert torch.allclose(g1, g2, rtol=1e-5, atol=1e-7)
    # the bootstrap choice matters: the other critic gives other returns
    torch.manual_seed(1)
    other = _reference_loss(ac, wm, start, terminal, ac.critic if bootstrap == "slow" else ac.slow_critic)
    assert not torch.allclose(other[1].detach(), c1)


def test_return_bootstrap_of_each_size():
    from dreamer_plugin.config import make_config
    from dreamer_plugin.variants import VARIANT_CLASSES

    assert make_config("debug").return_bootstrap == "critic"  # DreamerV3 2023
    assert make_config("paper").return_bootstrap == "slow"  # the paper's V^-
    for cls in VARIANT_CLASSES.values():
        for size, values in cls.sizes.items():
            assert values["return_bootstrap"] == "slow", (cls.__name__, size)
    with pytest.raises(ValueError, match="return_bootstrap"):
        make_config("debug", return_bootstrap="fast")


def test_actor_state_info_tells_a_constant_actor_from_one_that_reads_its_state():
    from dreamer_plugin.behavior import actor_state_info

    def dist(logits):  # (N, A) -> the (H = 1, N) Categorical that ActorCritic.loss builds
        return torch.distributions.Categorical(logits=logits[None])

    n, a = 64, 8
    one = torch.full((n, a), -20.0)
    one[:, 3] = 20.0  # every state picks action 3: committed, and blind to the state
    assert float(actor_state_info(dist(one), True)) == pytest.approx(0.0, abs=1e-6)
    per_state = torch.full((n, a), -20.0)
    per_state[torch.arange(n), torch.arange(n) % a] = 20.0  # a different sure action per state
    assert float(actor_state_info(dist(per_state), True)) == pytest.approx(math.log(a), abs=1e-4)
    uniform = torch.zeros((n, a))  # not committed and not reading the state either
    assert float(actor_state_info(dist(uniform), True)) == pytest.approx(0.0, abs=1e-6)
    assert math.isnan(float(actor_state_info(dist(uniform), False)))
