"""VAIL discriminator: bottleneck KL, beta dual ascent, learning to separate, reward."""
import math

import numpy as np
import pytest
import torch
from torch.distributions import Normal, kl_divergence

from speedpaper.agents import VAIL, VAILDiscriminator, bottleneck_kl


def test_bottleneck_kl_closed_form():
    # z = 2: mu = (1, 0), logvar = (0, log 4): 0.5 * [(1 + 1 - 0 - 1) + (0 + 4 - log 4 - 1)]
    mu = torch.tensor([[1.0, 0.0], [0.0, 0.0]])
    logvar = torch.tensor([[0.0, math.log(4.0)], [0.0, 0.0]])
    first = 0.5 * (1.0 + (3.0 - math.log(4.0)))
    assert float(bottleneck_kl(mu, logvar)) == pytest.approx((first + 0.0) / 2)

    g = torch.Generator().manual_seed(0)
    mu = torch.randn(16, 8, generator=g)
    logvar = torch.randn(16, 8, generator=g)
    ref = kl_divergence(Normal(mu, torch.exp(0.5 * logvar)), Normal(0.0, 1.0)).sum(-1).mean()
    torch.testing.assert_close(bottleneck_kl(mu, logvar), ref)


def test_discriminator_shapes_and_init():
    g = torch.Generator().manual_seed(0)
    d = VAILDiscriminator(generator=g)
    logits, mu, logvar = d(torch.randn(5, 36, generator=g), g)
    assert logits.shape == (5, 1) and mu.shape == (5, 128) and logvar.shape == (5, 128)
    for layer in (d.mu_head, d.logvar_head, d.decoder):           # Normc: unit Frobenius norm
        assert float(layer.weight.detach().norm()) == pytest.approx(1.0, rel=1e-5)
    w = d.encoder.layers[0].weight.detach()                       # xavier_uniform(gain sqrt 2)
    bound = math.sqrt(2.0) * math.sqrt(6.0 / (36 + 256))
    assert float(w.abs().max()) <= bound and float(w.abs().max()) > 0.9 * bound


def test_reward_formula_and_stochastic_z():
    vail = VAIL(state_dim=4, hidden=(8, 8), z_dim=3, generator=torch.Generator().manual_seed(0))
    states = np.random.default_rng(0).normal(size=(6, 4))
    r = vail.reward(states, torch.Generator().manual_seed(5))
    logits, _, _ = vail.discriminator(torch.tensor(states, dtype=torch.float32), torch.Generator().manual_seed(5))
    p = torch.sigmoid(logits.squeeze(-1)).detach().numpy()
    assert r.dtype == np.float64 and r.shape == (6,)
    np.testing.assert_allclose(r, -np.log(1.0 - p + 1e-8), rtol=1e-5)
    assert np.all(r >= 0) and np.all(r <= -math.log(1e-8) + 1e-6)
    r_other = vail.reward(states, torch.Generator().manual_seed(6))
    assert not np.array_equal(r, r_other)                        # z is sampled


def _small_vail(**kwargs):
    return VAIL(state_dim=4, hidden=(16, 8), z_dim=4, generator=torch.Generator().manual_seed(0), **kwargs)


def test_beta_dual_ascent_follows_formula():
    rng = np.random.default_rng(0)
    vail = _small_vail(beta0=0.3, lr_beta=1e-2, info_constraint=0.0)
    g = torch.Generator().manual_seed(0)
    beta = 0.3
    for _ in range(3):
        stats = vail.update(rng.normal(size=(50, 4)), rng.normal(1.0, 1.0, size=(50, 4)), g)
        beta = max(0.0, beta + 1e-2 * (stats["kl"] - 0.0))
        assert stats["beta"] == pytest.approx(beta, rel=1e-12)
        assert float(vail.beta) == pytest.approx(beta, rel=1e-12)
        assert stats["loss"] == pytest.approx(stats["bce"] + (beta - 1e-2 * stats["kl"]) * stats["kl"], rel=1e-5)


def test_beta_is_clipped_at_zero():
    rng = np.random.default_rng(1)
    vail = _small_vail(beta0=0.1, lr_beta=1.0, info_constraint=1e3)   # KL - I_c << 0
    g = torch.Generator().manual_seed(0)
    stats = vail.update(rng.normal(size=(20, 4)), rng.normal(size=(20, 4)), g)
    assert stats["beta"] == 0.0 and float(vail.beta) == 0.0
    stats = vail.update(rng.normal(size=(20, 4)), rng.normal(size=(20, 4)), g)
    assert stats["beta"] == 0.0
    assert stats["loss"] == pytest.approx(stats["bce"], rel=1e-6)     # beta = 0 removes the bottleneck term


def test_update_updates_standardizer_with_both_sets():
    vail = _small_vail()
    pol, exp = np.zeros((10, 4)), np.ones((30, 4))
    vail.update(pol, exp, torch.Generator().manual_seed(0))
    assert float(vail.standardizer.count) == pytest.approx(40.01)
    np.testing.assert_allclose(vail.standardizer.sum.numpy(), np.full(4, 30.0))


def test_discriminator_separates_shifted_gaussians():
    rng = np.random.default_rng(0)
    g = torch.Generator().manual_seed(0)
    vail = VAIL(state_dim=8, hidden=(64, 32), z_dim=16, lr=1e-3, generator=torch.Generator().manual_seed(1))
    shift = 1.5            # per dim; Bayes accuracy Phi(1.5 * sqrt(8) / 2) ~ 0.98
    for _ in range(300):
        policy = rng.normal(size=(500, 8))
        expert = rng.normal(shift, 1.0, size=(500, 8))
        stats = vail.update(policy, expert, g)
    assert stats["acc_policy"] > 0.9 and stats["acc_expert"] > 0.9
    test_policy, test_expert = rng.normal(size=(2000, 8)), rng.normal(shift, 1.0, size=(2000, 8))
    with torch.no_grad():
        lp = vail.discriminator(torch.tensor(test_policy, dtype=torch.float32), g)[0].squeeze(-1)
        le = vail.discriminator(torch.tensor(test_expert, dtype=torch.float32), g)[0].squeeze(-1)
    accuracy = 0.5 * (float((lp < 0).float().mean()) + float((le > 0).float().mean()))
    assert accuracy > 0.9
    # Expert-like states earn more imitation reward.
    assert vail.reward(test_expert, g).mean() > vail.reward(test_policy, g).mean() + 1.0


def test_vail_update_non_finite_raises():
    vail = _small_vail()
    bad = np.zeros((10, 4))
    bad[0, 0] = np.nan
    before = {k: v.clone() for k, v in vail.state_dict().items() if isinstance(v, torch.Tensor)}
    with pytest.raises(FloatingPointError, match="VAIL"):
        vail.update(bad, np.ones((10, 4)), torch.Generator().manual_seed(0))
    after = vail.state_dict()
    for k, v in before.items():                     # parameters, standardizer and beta untouched
        assert torch.equal(v, after[k]), k


def test_accuracy_ceiling_values():
    from speedpaper.agents.vail import accuracy_ceiling

    assert accuracy_ceiling(0.0) == pytest.approx(0.5, abs=1e-9)
    assert accuracy_ceiling(math.log(2.0)) == 1.0
    assert accuracy_ceiling(0.1) == pytest.approx(0.7195, abs=2e-3)     # H_b(0.2805) = ln 2 - 0.1
    values = [accuracy_ceiling(c) for c in np.linspace(0.0, 0.69, 12)]
    assert all(a < b for a, b in zip(values, values[1:]))


def test_bottleneck_caps_accuracy_on_separable_data():
    """Perfectly separable data, the bottleneck held at 0.1 nats: accuracy stays near the Fano ceiling (0.72),
    while the same D without the bottleneck separates them."""
    from speedpaper.agents.vail import accuracy_ceiling

    def trained_accuracy(beta0, lr_beta):
        rng = np.random.default_rng(0)
        g = torch.Generator().manual_seed(0)
        vail = VAIL(state_dim=8, hidden=(32, 16), z_dim=8, lr=1e-3, beta0=beta0, lr_beta=lr_beta,
                    info_constraint=0.1, generator=torch.Generator().manual_seed(1))
        accs = []
        for step in range(250):
            stats = vail.update(rng.normal(size=(200, 8)), rng.normal(4.0, 1.0, size=(200, 8)), g)
            if step >= 200:
                accs.append(0.5 * (stats["acc_policy"] + stats["acc_expert"]))
        return float(np.mean(accs)), stats["kl"]

    free, _ = trained_accuracy(0.0, 0.0)
    capped, kl = trained_accuracy(1.0, 0.5)
    assert free > 0.99
    assert kl < 0.2
    assert capped < accuracy_ceiling(0.2) + 0.02
