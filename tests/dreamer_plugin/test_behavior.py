import numpy as np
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
