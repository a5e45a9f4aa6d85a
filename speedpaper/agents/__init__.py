"""Learning components: Gaussian policy, critic, GAE, TRPO step, VAIL discriminator, reward mixing (torch, CPU).

One module per piece: ``standardizer``, ``nets`` (initialisers, MLP), ``policy``, ``critic``, ``gae``, ``trpo``,
``vail``, ``reward``; ``timing`` measures one full update (``python -m speedpaper.agents.timing``).
Numbers follow the original mushroom-rl 1.10 TRPO + imitation_lib VAIL stack (reference sections 5-7).

Per fit (every 1000 env steps) the training loop is expected to do, as ``GAIL.fit`` / ``SpeedVAIL.fit``:
    standardizer.update(obs)                                  # shared policy/critic standardizer, once
    r = mix_rewards(vail.reward(obs[:, :36], g), r_speed, 0.3)
    adv, v_target = compute_gae(r, V(s), V(s'), terminated, truncated)
    trpo.update(obs, actions, adv)                            # normalises adv itself
    critic.fit(obs, v_target, generator=g)                    # 5 epochs, minibatch 256
    every 3rd fit: vail.update(obs[:, :36], expert_states, g) # one Adam step on 2000 states

Original quirks kept:
    * NormcInitializer = the whole weight matrix normalised to unit Frobenius norm (its std argument is
      ignored); biases keep the PyTorch default; the D encoder uses xavier_uniform(sqrt 2).
    * Cumulative (all-time) standardizer with sum/sumsq/count starting at 0/1e-2/1e-2 and std floor 0.1; one
      standardizer shared by policy and critic (target-speed input included), a separate one for D.
    * beta's dual ascent runs once per D step inside the loss D trains with (the copy that actually moves;
      the agent-level beta the original logs never changes). D takes a single Adam step per update.
    * z stays stochastic when computing the imitation reward; the reward uses the pre-step state s_t.
    * GAE treats the end of each batch as a cut but still bootstraps there with V(s') unless terminated.
    * TRPO: advantages normalised; ent_coef 1e-3 in the surrogate; cg_damping 0.1; 25 CG iterations;
      line search accepts only if KL <= 1.5 max_kl AND the surrogate does not decrease.
    * No action squashing; log_std state-independent and part of the TRPO parameter vector (last).

Original quirks fixed (deliberately):
    * The standardizers do not update on every forward pass (the original updates on each action draw, value
      evaluation, Fisher product, ...). They update explicitly: once per fit with that batch's observations
      (policy/critic) and once per D update with its 2000 inputs (D).

Implementation choices (same mathematics as the original):
    * Fisher-vector products use the exact Gauss-Newton form of the KL Hessian at theta_old,
      J^T diag(1/std^2) J / B (+ 2 I on log_std), applied through one cached linearisation of the mean network,
      instead of re-running double backprop; it equals grad(grad(KL) . v) (tested).
    * All randomness comes from explicit ``torch.Generator`` objects (sampling, z noise, critic shuffling);
      initialisers take an optional generator (else torch's global RNG).
    * Checkpoints: ``state_dict()`` of the policy, critic and VAIL include the standardizers, beta and the
      Adam states (``get_extra_state``) and load with ``torch.load(weights_only=True)``.
"""
from .critic import Critic
from .gae import compute_gae
from .nets import MLP, MLPLinearization, make_linear, normc_, xavier_relu_
from .policy import GaussianPolicy, gaussian_entropy, gaussian_kl, gaussian_log_prob
from .reward import mix_rewards
from .standardizer import Standardizer
from .trpo import TRPO, conjugate_gradient, make_fisher_vector_product
from .vail import VAIL, VAILDiscriminator, accuracy_ceiling, bottleneck_kl

__all__ = [
    "Critic", "compute_gae", "MLP", "MLPLinearization", "make_linear", "normc_", "xavier_relu_",
    "GaussianPolicy", "gaussian_entropy", "gaussian_kl", "gaussian_log_prob", "mix_rewards", "Standardizer",
    "TRPO", "conjugate_gradient", "make_fisher_vector_product", "VAIL", "VAILDiscriminator", "accuracy_ceiling", "bottleneck_kl",
]
