"""Variational adversarial imitation (VAIL, imitation_lib ``VAIL_TRPO``; reference sections 5.2-5.5).

Discriminator (``VariationalNet``) on the 36 kinematic state entries (no actions, no next state; a run with
``TrainConfig.disc_features="positions"`` gives it the 17 positions only, a deviation, see README):
    h = encoder(standardizer(s))          36 -> 256 -> 128, ReLU after both layers, xavier_uniform(gain sqrt 2)
    mu, logvar = Linear(128, z)(h), Linear(128, z)(h)        z = 128, Normc weights
    z = mu + exp(logvar / 2) * eps,  eps ~ N(0, I)         (reparameterised, always stochastic)
    logit = Linear(z, 1)(z)                                Normc weights
Biases keep the PyTorch default init.

Loss (``VDBLoss``) with labels expert = 1, policy = 0:
    KL   = mean_batch 0.5 * sum_z (mu^2 + exp(logvar) - logvar - 1)
    loss = BCE_with_logits(logit, label) + beta * (KL - I_c)
then, after each step, the dual ascent  beta <- max(0, beta + lr_beta * (KL - I_c))
(beta0 = 0.1, I_c = 0.1, lr_beta = 1e-5; Adam lr 5e-5).

Imitation reward (section 5.3): r_disc = -log(1 - sigmoid(D(z)) + 1e-8), in [0, ~18.42], with z sampled
(the original keeps the reparameterisation stochastic at reward time; we keep it).

``VAIL.update`` follows ``_fit_discriminator``: the D standardizer is updated once with the concatenated
policy and expert states, then one Adam step on the whole batch (the original's single 2048-sample
minibatch for 2000 samples; ``n_steps`` allows more). The caller decides when to call it (every 3rd fit in the
paper) and draws the expert states (1000 without replacement at the current target speed).

``VAIL.state_dict()`` holds the discriminator, its standardizer, beta (a buffer) and the Adam state.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from .nets import MLP, make_linear, normc_, xavier_relu_
from .standardizer import Standardizer


def bottleneck_kl(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """Mean over the batch of KL(N(mu, exp(logvar)) || N(0, I)), summed over z: (B, z) -> scalar (nats)."""
    return (0.5 * (mu**2 + torch.exp(logvar) - logvar - 1.0).sum(-1)).mean()


def accuracy_ceiling(info_constraint: float) -> float:
    """Highest balanced accuracy a discriminator can reach through a bottleneck of ``info_constraint`` nats.

    The KL term bounds I(X; Z), and the label Y -> X -> Z, so I(Y; Z) <= I_c. Fano's inequality for a binary
    label gives H_b(P_error) >= H(Y | Z) >= ln 2 - I_c, hence accuracy <= 1 - H_b^-1(ln 2 - I_c). 0.1 nats cap
    the accuracy at 0.72 however different policy and expert are; 0.5 nats at 0.95.
    """
    from scipy.optimize import brentq

    remaining = math.log(2.0) - float(info_constraint)
    if remaining <= 0.0:
        return 1.0
    binary_entropy = lambda p: -p * math.log(p) - (1.0 - p) * math.log1p(-p)
    return 1.0 - brentq(lambda p: binary_entropy(p) - remaining, 1e-12, 0.5)


class VAILDiscriminator(nn.Module):
    """``forward(states (B, state_dim), generator) -> (logits (B, 1), mu (B, z), logvar (B, z))``."""

    def __init__(self, state_dim: int = 36, hidden: Sequence[int] = (256, 128), z_dim: int = 128,
                 standardizer: Standardizer | None = None, generator: torch.Generator | None = None):
        super().__init__()
        self.state_dim, self.z_dim = int(state_dim), int(z_dim)
        self.standardizer = standardizer if standardizer is not None else nn.Identity()
        self.encoder = MLP((self.state_dim, *hidden), weight_init=xavier_relu_, relu_output=True, generator=generator)
        self.mu_head = make_linear(hidden[-1], self.z_dim, normc_, generator)
        self.logvar_head = make_linear(hidden[-1], self.z_dim, normc_, generator)
        self.decoder = make_linear(self.z_dim, 1, normc_, generator)

    def forward(self, states: torch.Tensor, generator: torch.Generator):
        h = self.encoder(self.standardizer(states))
        mu, logvar = self.mu_head(h), self.logvar_head(h)
        eps = torch.randn(mu.shape, generator=generator, dtype=mu.dtype, device=mu.device)
        z = mu + torch.exp(0.5 * logvar) * eps
        return self.decoder(z), mu, logvar


class VAIL(nn.Module):
    """Discriminator + its own Standardizer + Adam + the information-bottleneck multiplier beta."""

    def __init__(self, state_dim: int = 36, hidden: Sequence[int] = (256, 128), z_dim: int = 128, lr: float = 5e-5,
                 beta0: float = 0.1, lr_beta: float = 1e-5, info_constraint: float = 0.1, n_steps: int = 1,
                 generator: torch.Generator | None = None):
        super().__init__()
        self.discriminator = VAILDiscriminator(state_dim, hidden, z_dim, Standardizer(state_dim), generator)
        self.register_buffer("beta", torch.tensor(float(beta0), dtype=torch.float64))
        self.lr_beta = float(lr_beta)
        self.info_constraint = float(info_constraint)
        self.n_steps = int(n_steps)
        self.optimizer = torch.optim.Adam(self.discriminator.parameters(), lr=lr, fused=True)

    @property
    def standardizer(self) -> Standardizer:
        return self.discriminator.standardizer

    @torch.no_grad()
    def reward(self, states: np.ndarray, generator: torch.Generator) -> np.ndarray:
        """r_disc = -log(1 - sigmoid(D(z)) + 1e-8) for states (B, state_dim): float64 (B,), stochastic z."""
        states_t = torch.as_tensor(np.asarray(states), dtype=torch.float32)
        logits, _, _ = self.discriminator(states_t, generator)
        p = torch.sigmoid(logits.squeeze(-1))
        return (-torch.log(1.0 - p + 1e-8)).numpy().astype(np.float64)

    def update(self, policy_states: np.ndarray, expert_states: np.ndarray, generator: torch.Generator,
               n_steps: int | None = None) -> dict[str, float]:
        """Train D to tell expert (label 1) from policy (label 0) states; returns the last step's statistics.

        Returns floats: loss, bce, kl (bottleneck KL before the step), beta (after its update), acc_policy and
        acc_expert (fraction classified correctly by the logits of the last training forward pass).
        """
        policy_t = torch.as_tensor(np.asarray(policy_states), dtype=torch.float32)
        expert_t = torch.as_tensor(np.asarray(expert_states), dtype=torch.float32)
        states = torch.cat([policy_t, expert_t])
        labels = torch.cat([torch.zeros(len(policy_t)), torch.ones(len(expert_t))])
        if not torch.isfinite(states).all():
            raise FloatingPointError("VAIL: policy or expert states contain non-finite values")
        self.standardizer.update(states)

        stats: dict[str, float] = {}
        for _ in range(self.n_steps if n_steps is None else int(n_steps)):
            logits, mu, logvar = self.discriminator(states, generator)
            logits = logits.squeeze(-1)
            bce = F.binary_cross_entropy_with_logits(logits, labels)
            kl = bottleneck_kl(mu, logvar)
            beta = float(self.beta)
            loss = bce + beta * (kl - self.info_constraint)
            if not torch.isfinite(loss):
                raise FloatingPointError("VAIL: non-finite discriminator loss")
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.optimizer.step()
            # Dual ascent on beta, once per D step, with the KL of this step (as VDBLoss does).
            kl_value = float(kl.detach())
            self.beta.fill_(max(0.0, beta + self.lr_beta * (kl_value - self.info_constraint)))
            logits = logits.detach()
            n_p = len(policy_t)
            stats = {"loss": float(loss.detach()), "bce": float(bce.detach()), "kl": kl_value,
                     "beta": float(self.beta),
                     "acc_policy": float((logits[:n_p] < 0).float().mean()),
                     "acc_expert": float((logits[n_p:] > 0).float().mean())}
        return stats

    # Adam state travels in state_dict() under "_extra_state".
    def get_extra_state(self) -> dict:
        return {"optimizer": self.optimizer.state_dict()}

    def set_extra_state(self, state: dict) -> None:
        self.optimizer.load_state_dict(state["optimizer"])
