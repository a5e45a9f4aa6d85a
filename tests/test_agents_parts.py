"""Standardizer, policy, critic, reward mixing and checkpoint round trips."""
import io
import math

import numpy as np
import pytest
import torch
from torch.distributions import Normal, kl_divergence

from speedpaper.agents import VAIL, Critic, GaussianPolicy, Standardizer, TRPO, mix_rewards, normc_


# -- Standardizer ---------------------------------------------------------------------------------------------
def test_standardizer_initial_state_is_identity():
    std = Standardizer(3)
    np.testing.assert_array_equal(std.mean.numpy(), np.zeros(3))
    np.testing.assert_allclose(std.std.numpy(), np.ones(3))
    x = torch.randn(4, 3)
    torch.testing.assert_close(std(x), x)


def test_standardizer_matches_numpy_with_initial_offsets():
    rng = np.random.default_rng(0)
    std = Standardizer(5)
    batches = [rng.normal(loc=[0, 1, -2, 5, 0], scale=[1, 2, 0.5, 3, 1], size=(n, 5)) for n in (7, 100, 33)]
    std.update(batches[0])
    std.update(torch.tensor(batches[1], dtype=torch.float32))
    std.update(batches[2])
    data = np.concatenate([batches[0], batches[1].astype(np.float32), batches[2]])
    count = len(data) + 1e-2
    mean = data.sum(0) / count
    var = (np.sum(data**2, 0) + 1e-2) / count - mean**2
    np.testing.assert_allclose(std.mean.numpy(), mean, rtol=1e-12)
    np.testing.assert_allclose(std.std.numpy(), np.sqrt(np.maximum(var, 1e-2)), rtol=1e-12)
    # With this much data the offsets barely matter: close to numpy's plain mean / std.
    np.testing.assert_allclose(std.mean.numpy(), data.mean(0), atol=2e-3)
    np.testing.assert_allclose(std.std.numpy(), data.std(0), rtol=1e-3)

    x = torch.tensor(rng.normal(size=(6, 5)), dtype=torch.float32)
    out = std(x)
    assert out.dtype == torch.float32
    np.testing.assert_allclose(out.numpy(), (x.numpy() - mean) / np.sqrt(var), rtol=1e-5, atol=1e-6)
    assert float(std.count) == pytest.approx(count)              # forward never updates


def test_standardizer_std_floor():
    std = Standardizer(2)
    std.update(np.stack([np.full(50, 3.0), np.linspace(-1, 1, 50)], axis=1))
    assert float(std.std[0]) == pytest.approx(0.1)                # constant column -> floor
    assert float(std.std[1]) > 0.5
    std2 = Standardizer(1, std_floor=0.5)
    std2.update(np.zeros((10, 1)))
    assert float(std2.std[0]) == pytest.approx(0.5)


def test_standardizer_rejects_non_finite():
    std = Standardizer(2)
    with pytest.raises(FloatingPointError, match="Standardizer"):
        std.update(np.array([[1.0, np.inf]]))
    assert float(std.count) == pytest.approx(1e-2)


# -- Policy ---------------------------------------------------------------------------------------------------
def test_policy_init_and_shapes():
    policy = GaussianPolicy(generator=torch.Generator().manual_seed(0))
    for layer in policy.mu_net.layers:
        assert float(layer.weight.detach().norm()) == pytest.approx(1.0, rel=1e-5)
        bound = 1.0 / math.sqrt(layer.in_features)
        assert float(layer.bias.detach().abs().max()) <= bound
    torch.testing.assert_close(policy.log_std.detach(), torch.full((13,), math.log(0.5)))
    assert policy.num_params() == 37 * 512 + 512 + 512 * 256 + 256 + 256 * 13 + 13 + 13
    again = GaussianPolicy(generator=torch.Generator().manual_seed(0))
    assert torch.equal(policy.get_flat_params(), again.get_flat_params())

    g = torch.Generator().manual_seed(1)
    obs = np.random.default_rng(0).normal(size=(4, 37))
    a = policy.act(obs, g)
    assert a.shape == (4, 13) and a.dtype == np.float64
    a1 = policy.act(obs[0], g)
    assert a1.shape == (13,)
    np.testing.assert_allclose(policy.act(obs, g, deterministic=True),
                               policy.mean(torch.tensor(obs, dtype=torch.float32)).detach().numpy(), rtol=1e-6)


def test_normc_is_frobenius_normalisation():
    w = torch.empty(20, 30)
    normc_(w, torch.Generator().manual_seed(0))
    assert float(w.norm()) == pytest.approx(1.0, rel=1e-6)
    assert float(w.norm(dim=0).std()) > 0      # not per-column normalisation


def test_policy_distribution_matches_torch_distributions():
    g = torch.Generator().manual_seed(0)
    policy = GaussianPolicy(obs_dim=5, act_dim=3, hidden=(8,), generator=g)
    with torch.no_grad():
        policy.log_std.copy_(torch.tensor([-1.0, 0.0, 0.5]))
    obs = torch.randn(6, 5, generator=g)
    actions = policy.sample(obs, g)
    dist = Normal(policy.mean(obs), torch.exp(policy.log_std))
    torch.testing.assert_close(policy.log_prob(obs, actions), dist.log_prob(actions).sum(-1))
    torch.testing.assert_close(policy.entropy(), dist.entropy()[0].sum())
    old_mean = policy.mean(obs).detach() + 0.3
    old_log_std = policy.log_std.detach() - 0.2
    ref = kl_divergence(Normal(old_mean, torch.exp(old_log_std)), dist).sum(-1).mean()
    torch.testing.assert_close(policy.kl(obs, old_mean, old_log_std), ref)
    # Sampling uses only the explicit generator.
    a1 = policy.sample(obs, torch.Generator().manual_seed(3))
    a2 = policy.sample(obs, torch.Generator().manual_seed(3))
    assert torch.equal(a1, a2)


def test_flat_params_round_trip():
    policy = GaussianPolicy(obs_dim=4, act_dim=2, hidden=(5,), generator=torch.Generator().manual_seed(0))
    theta = policy.get_flat_params()
    assert theta.shape == (policy.num_params(),)
    assert torch.equal(theta[-2:], policy.log_std.detach())      # log_std is last
    policy.set_flat_params(theta * 2)
    torch.testing.assert_close(policy.get_flat_params(), theta * 2)
    with pytest.raises(ValueError):
        policy.set_flat_params(theta[:-1])


# -- Critic ---------------------------------------------------------------------------------------------------
def test_critic_fit_reduces_mse():
    g = torch.Generator().manual_seed(0)
    std = Standardizer(6)
    critic = Critic(obs_dim=6, hidden=(64, 64), standardizer=std, lr=1e-3, generator=g)
    obs = torch.randn(1000, 6, generator=g) * 3 + 1
    std.update(obs)
    targets = 2.0 * obs[:, 0] - obs[:, 1] ** 2 / 3 + 5.0
    with torch.no_grad():
        mse0 = float(((critic.value(obs) - targets) ** 2).mean())
    losses = [critic.fit(obs, targets, generator=g) for _ in range(20)]
    with torch.no_grad():
        mse1 = float(((critic.value(obs) - targets) ** 2).mean())
    assert critic.value(obs).shape == (1000,)
    assert mse1 < 0.05 * mse0
    assert losses[-1] < losses[0]
    np.testing.assert_allclose(critic.predict(obs.numpy()), critic.value(obs).detach().numpy(), rtol=1e-6)


def test_critic_fit_rejects_non_finite_targets():
    critic = Critic(obs_dim=3, hidden=(4,), generator=torch.Generator().manual_seed(0))
    with pytest.raises(FloatingPointError, match="targets"):
        critic.fit(torch.zeros(5, 3), torch.tensor([0, 1, float("nan"), 0, 0]), generator=torch.Generator())


# -- Reward mixing --------------------------------------------------------------------------------------------
def test_mix_rewards():
    r_disc, r_speed = np.array([1.0, 2.0]), np.array([10.0, 20.0])
    np.testing.assert_allclose(mix_rewards(r_disc, r_speed, 0.0), r_disc)
    np.testing.assert_allclose(mix_rewards(r_disc, r_speed, 1.0), r_speed)
    np.testing.assert_allclose(mix_rewards(r_disc, r_speed, 0.5), [5.5, 11.0])
    np.testing.assert_allclose(mix_rewards(r_disc, r_speed, 0.3), 0.7 * r_disc + 0.3 * r_speed)
    torch.testing.assert_close(mix_rewards(torch.ones(2), torch.zeros(2), 0.25), torch.full((2,), 0.75))


@pytest.mark.parametrize("bad", [-0.1, 1.5, float("nan"), float("inf"), "0.3", None, True])
def test_mix_rewards_rejects_bad_ratio(bad):
    with pytest.raises(ValueError, match="speed_ratio"):
        mix_rewards(np.ones(2), np.ones(2), bad)


# -- Checkpoints ----------------------------------------------------------------------------------------------
def _build(seed):
    g = torch.Generator().manual_seed(seed)
    std = Standardizer(37)
    policy = GaussianPolicy(hidden=(32, 16), standardizer=std, generator=g)
    critic = Critic(hidden=(32, 16), standardizer=std, generator=g)
    vail = VAIL(hidden=(32, 16), z_dim=8, generator=g)
    return std, policy, critic, vail


def test_state_dict_round_trip_restores_everything():
    rng = np.random.default_rng(0)
    g = torch.Generator().manual_seed(0)
    std, policy, critic, vail = _build(0)
    obs = torch.tensor(rng.normal(size=(300, 37)), dtype=torch.float32)
    std.update(obs)
    actions = policy.sample(obs, g).detach()
    TRPO(policy).update(obs, actions, torch.tensor(rng.normal(size=300)))
    critic.fit(obs, torch.tensor(rng.normal(size=300)), epochs=2, generator=g)
    for _ in range(3):
        vail.update(obs[:, :36].numpy(), rng.normal(1.0, 1.0, size=(300, 36)), g, n_steps=2)
    assert float(vail.beta) != 0.1

    buffer = io.BytesIO()
    torch.save({"policy": policy.state_dict(), "critic": critic.state_dict(), "vail": vail.state_dict()}, buffer)
    buffer.seek(0)
    checkpoint = torch.load(buffer, weights_only=True)

    _, policy2, critic2, vail2 = _build(123)   # different initial weights, fresh standardizers and optimizers
    policy2.load_state_dict(checkpoint["policy"])
    critic2.load_state_dict(checkpoint["critic"])
    vail2.load_state_dict(checkpoint["vail"])
    assert policy2.standardizer is critic2.standardizer           # still shared after loading
    assert float(vail2.beta) == float(vail.beta)

    test_obs = torch.tensor(rng.normal(size=(50, 37)), dtype=torch.float32)
    assert torch.equal(policy.mean(test_obs), policy2.mean(test_obs))
    assert torch.equal(policy.log_std, policy2.log_std)
    assert torch.equal(critic.value(test_obs), critic2.value(test_obs))
    np.testing.assert_array_equal(vail.reward(test_obs[:, :36].numpy(), torch.Generator().manual_seed(9)),
                                  vail2.reward(test_obs[:, :36].numpy(), torch.Generator().manual_seed(9)))

    # Training continues identically: the Adam states (moments, step counts) and beta came back too.
    targets = torch.tensor(rng.normal(size=300), dtype=torch.float32)
    l1 = critic.fit(obs, targets, generator=torch.Generator().manual_seed(5))
    l2 = critic2.fit(obs, targets, generator=torch.Generator().manual_seed(5))
    assert l1 == l2
    assert torch.equal(critic.value(test_obs), critic2.value(test_obs))
    expert = rng.normal(1.0, 1.0, size=(300, 36))
    s1 = vail.update(obs[:, :36].numpy(), expert, torch.Generator().manual_seed(6))
    s2 = vail2.update(obs[:, :36].numpy(), expert, torch.Generator().manual_seed(6))
    assert s1 == s2
    for p, q in zip(vail.parameters(), vail2.parameters()):
        assert torch.equal(p, q)


def test_fit_cost_model_matches_the_networks():
    """The MAC counts of agents.cost use the same layer sizes as the networks the trainer builds."""
    from speedpaper.agents.cost import fit_macs, mlp_macs
    from speedpaper.agents.critic import Critic
    from speedpaper.agents.policy import GaussianPolicy
    from speedpaper.agents.vail import VAILDiscriminator
    from speedpaper.train import TrainConfig

    def weight_entries(module):  # one MAC per weight entry per sample
        return sum(m.weight.numel() for m in module.modules() if isinstance(m, torch.nn.Linear))

    cfg = TrainConfig(fvp_subsample=5)
    pm = weight_entries(GaussianPolicy(37, 13, cfg.policy_hidden))
    cm = weight_entries(Critic(37, cfg.critic_hidden))
    dm = weight_entries(VAILDiscriminator(36, cfg.disc_hidden, cfg.z_dim))
    assert pm == mlp_macs((37, *cfg.policy_hidden, 13)) == 37 * 512 + 512 * 256 + 256 * 13
    macs = fit_macs(cfg)
    assert macs["inference"] == 1000 * pm
    assert macs["critic_fit"] == 5 * 1000 * 3 * cm
    assert macs["disc_reward"] == 1000 * dm
    assert macs["trpo_cg"] == 26 * 200 * 4 * pm
    assert macs["total"] == pytest.approx(sum(v for k, v in macs.items() if k != "total"))
    assert fit_macs(TrainConfig(fvp_subsample=1))["trpo_cg"] == 5 * macs["trpo_cg"]
