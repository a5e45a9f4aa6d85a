"""Arithmetic cost of one fit (every ``steps_per_fit`` env steps): multiply-accumulates (MACs) by component.

A lower bound on update time follows from dividing by the machine's sustained matrix-multiply rate; it tells
whether a throughput target is reachable with given network sizes and schedule, before any profiling.

Counting rules (dense layers, per sample; ``m`` = sum of in x out over the layers of a network):
    forward pass                       m
    backward (input and weight grads)  2 m
    Jacobian-vector product            2 m   (tangent W dx + dW x)
    Fisher-vector product              4 m   (one jvp and one vjp through the cached linearisation)
Biases, activations and the Gaussian terms are ignored (they are O(width), not O(width^2)).
"""
from __future__ import annotations

from collections.abc import Sequence


def mlp_macs(sizes: Sequence[int]) -> int:
    """MACs of one forward pass of a dense network with layer widths ``sizes`` (in, hidden..., out)."""
    return int(sum(a * b for a, b in zip(sizes[:-1], sizes[1:])))


def fit_macs(cfg, obs_dim: int = 37, act_dim: int = 13, disc_dim: int = 36,
             line_search_candidates: float = 1.0) -> dict[str, float]:
    """MACs of one fit of ``cfg`` (a ``TrainConfig``) by component, plus ``"total"``.

    Components: inference (sampling actions during collection), disc_reward, critic_values (V(s), V(s')),
    trpo_gradient (linearisation + surrogate gradient), trpo_cg (cg_iters + 1 Fisher products on every
    ``fvp_subsample``-th state), trpo_line_search, critic_fit (epochs x batch, forward + backward),
    disc_update (averaged over ``disc_every`` fits).
    """
    B = int(cfg.steps_per_fit)
    pm = mlp_macs((obs_dim, *cfg.policy_hidden, act_dim))
    cm = mlp_macs((obs_dim, *cfg.critic_hidden, 1))
    dm = mlp_macs((disc_dim, *cfg.disc_hidden)) + 2 * cfg.disc_hidden[-1] * cfg.z_dim + cfg.z_dim
    b_fisher = -(-B // max(1, int(cfg.fvp_subsample)))
    parts = {
        "inference": B * pm,
        "disc_reward": B * dm,
        "critic_values": 2 * B * cm,
        "trpo_gradient": B * pm + 2 * B * pm + (b_fisher * pm if cfg.fvp_subsample > 1 else 0),
        "trpo_cg": (cfg.cg_iters + 1) * b_fisher * 4 * pm,
        "trpo_line_search": line_search_candidates * B * pm,
        "critic_fit": cfg.critic_epochs * B * 3 * cm,
        "disc_update": 2 * cfg.disc_batch * 3 * dm / cfg.disc_every,
    }
    parts["total"] = float(sum(parts.values()))
    return {k: float(v) for k, v in parts.items()}
