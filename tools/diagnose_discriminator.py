"""Diagnostics for issue 5: what the discriminator sees and rewards, for one training run.

    python tools/diagnose_discriminator.py RUN_DIR      # e.g. training/optimal

Rolls out the run's exported policy at 1.25 m/s (8 stochastic episodes, fast physics), then prints
(1) the imitation reward of its current discriminator on policy vs expert states (mean, SD, 10th/90th percentile,
averaged over 5 noise draws), (2) the per-feature separability of policy vs expert states (Mann-Whitney AUC,
largest first) with each feature's mean +- SD, (3) D's saliency per feature, (4) the time each joint spends on
its stops, (5) how much r_disc per step the policy would gain if one feature (or all positions / velocities)
took expert values, (6) whether D can tell the expert motion from the same motion played faster (cadence).
"""
import sys

import numpy as np
import torch
from scipy.stats import mannwhitneyu

from speedpaper import layout
from speedpaper.checkpoint import load_checkpoint
from speedpaper.agents import VAIL
from speedpaper import pretrained
from speedpaper.evaluate import run_episodes
from speedpaper.synth import default_expert_data
from speedpaper.bench import time_at_joint_limits
from speedpaper.model import load_model
run = sys.argv[1]
st = load_checkpoint(f"{run}/checkpoint.pt")
cfg = st["config"]
v = VAIL(36, hidden=tuple(cfg["disc_hidden"]), z_dim=cfg["z_dim"]); v.load_state_dict(st["vail"])
ag = pretrained.load_file(f"{run}/policy.pt")
ro = run_episodes(ag.policy, [1.25]*8, horizon=1000, physics="fast", seed=1)
P = np.concatenate([ro.qpos[ro.alive][:, 2:], ro.qvel[ro.alive]], 1)
E = default_expert_data().states(1.25)
g = torch.Generator().manual_seed(0)
for name, X in (("policy", P), ("expert", E)):
    r = np.mean([v.reward(X, g) for _ in range(5)], 0)
    print(f"{name}: r_disc mean {r.mean():.3f} sd {r.std():.3f}  p10 {np.percentile(r,10):.3f} p90 {np.percentile(r,90):.3f}")
print("epoch", st["epoch"], "beta", float(v.beta))
print("feature separability (AUC), policy vs expert:")
rows = []
for i, n in enumerate(layout.OBS_NAMES[:layout.KINEMATIC_OBS_DIM]):
    a, b = P[:, i], E[:, i]
    u = mannwhitneyu(a, b).statistic / (len(a) * len(b))
    rows.append((max(u, 1 - u), n, a.mean(), a.std(), b.mean(), b.std()))
for r in sorted(rows, reverse=True):
    print("%.3f %-22s policy %8.3f +- %6.3f  expert %8.3f +- %6.3f" % r)

# (3) what D attends to: mean |d logit / d x| per feature, with x in D's own standardised units and z = mu
#     (the noise-free path), over the policy and expert states together.
disc = v.discriminator
X = torch.as_tensor(np.concatenate([P, E]), dtype=torch.float32)
with torch.no_grad():
    xs = disc.standardizer(X)
xs.requires_grad_(True)
h = disc.encoder(xs)
logit = disc.decoder(disc.mu_head(h)).sum()
grad = torch.autograd.grad(logit, xs)[0].abs().mean(0).numpy()
order = np.argsort(grad)[::-1]
names = layout.OBS_NAMES[:layout.KINEMATIC_OBS_DIM]
n_pos = layout.KINEMATIC_OBS_DIM - layout.NV
print("discriminator saliency (mean |dlogit/dx|, standardised x), largest first:")
for i in order[:12]:
    print("  %-22s %.4f" % (names[i], grad[i]))
print("  share of saliency on positions %.2f, on velocities %.2f" % (grad[:n_pos].sum() / grad.sum(), grad[n_pos:].sum() / grad.sum()))

# (4) joint limits: fraction of the alive steps within 2 % of the range (or beyond it), per joint
at_p = time_at_joint_limits(load_model("fast"), P[:, :n_pos])
at_e = time_at_joint_limits(load_model("fast"), E[:, :n_pos])
print("time at joint limits (policy / expert), joints with any:")
for joint in at_p:
    if at_p[joint] > 0.01 or at_e[joint] > 0.01:
        print("  %-22s %.2f / %.2f" % (joint, at_p[joint], at_e[joint]))

# (5) what fixing the posture would earn: mean change of r_disc per step when one feature of the policy's
#     states (or all positions / all velocities, from the same expert frames) is replaced by expert values
rng = np.random.default_rng(0)
base = np.mean([v.reward(P, g).mean() for _ in range(5)])
def gain(X):
    return np.mean([v.reward(X, g).mean() for _ in range(5)]) - base
idx = rng.integers(len(E), size=len(P))
X = P.copy(); X[:, :n_pos] = E[idx, :n_pos]
print("r_disc gain per step, all positions from expert frames: %+.3f" % gain(X))
X = P.copy(); X[:, n_pos:] = E[idx, n_pos:]
print("r_disc gain per step, all velocities from expert frames: %+.3f" % gain(X))
single = []
for i, n in enumerate(names):
    X = P.copy(); X[:, i] = E[rng.integers(len(E), size=len(P)), i]
    single.append((gain(X), n))
print("largest single-feature gains:", ", ".join("%s %+.3f" % (n, d) for d, n in sorted(single, reverse=True)[:5]))


# (6) cadence: the expert's own frames replayed `factor` times faster (same poses, velocities x factor, forward
#     speed kept at 1.25 m/s). If D rewards them like the expert, it cannot see that a gait steps too often.
def faster(states, segments, factor):
    out = []
    for a, b in segments:
        seg = states[a:b]
        t = np.arange(0.0, len(seg) - 1, factor)
        x = np.stack([np.interp(t, np.arange(len(seg)), seg[:, i]) for i in range(seg.shape[1])], 1)
        x[:, n_pos:] *= factor
        x[:, layout.dq("pelvis_tx")] = seg[:, layout.dq("pelvis_tx")].mean()
        out.append(x)
    return np.concatenate(out).astype(np.float32)


segs = default_expert_data().segments(1.25)
print("cadence sensitivity, mean r_disc per step (expert %.3f, policy %.3f):" % (
    np.mean([v.reward(E, g).mean() for _ in range(5)]), base))
for factor in (1.25, 1.5, 2.0):
    X = faster(E, segs, factor)
    print("  expert played %.2fx faster: %.3f" % (factor, np.mean([v.reward(X, g).mean() for _ in range(5)])))
