"""Diagnostics for issue 5: what the discriminator sees and rewards, for one training run.

    python tools/diagnose_discriminator.py RUN_DIR      # e.g. training/optimal

Rolls out the run's exported policy at 1.25 m/s (8 stochastic episodes, fast physics), then prints
(1) the imitation reward of its current discriminator on policy vs expert states (mean, SD, 10th/90th percentile,
averaged over 5 noise draws), (2) the per-feature separability of policy vs expert states (Mann-Whitney AUC,
largest first) with each feature's mean +- SD, (3) D's saliency per feature, (4) the time each joint spends on
its stops, (5) how much r_disc per step the policy would gain if one feature (or all positions / velocities)
took expert values, (6) whether D can tell the expert motion from the same motion played faster (cadence),
(7) the joint-velocity jitter of the gait: share of each sagittal joint velocity's power above 10 Hz, stochastic
vs deterministic actions vs the expert data.
Runs with ``disc_features="positions"`` score only the positions (sections 1, 3, 5 and 6 use D's own inputs).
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
feat = np.array(layout.DISC_FEATURES[cfg.get("disc_features", "all")])    # D's inputs among the 36 entries
vail = VAIL(len(feat), hidden=tuple(cfg["disc_hidden"]), z_dim=cfg["z_dim"]); vail.load_state_dict(st["vail"])


class _OnKinematic:
    """D scored on full 36-entry kinematic states (it sees only its own features)."""
    beta, discriminator = vail.beta, vail.discriminator

    @staticmethod
    def reward(X, gen):
        return vail.reward(np.asarray(X)[:, feat], gen)


v = _OnKinematic()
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
X = torch.as_tensor(np.concatenate([P, E])[:, feat], dtype=torch.float32)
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
    print("  %-22s %.4f" % (names[feat[i]], grad[i]))
on_pos = feat < n_pos
print("  share of saliency on positions %.2f, on velocities %.2f" % (grad[on_pos].sum() / grad.sum(), grad[~on_pos].sum() / grad.sum()))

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


# (7) jitter: share of the power spectrum of each sagittal joint velocity above 10 Hz (control at 100 Hz),
#     over the alive part of each episode after its first second; the expert data's is far below 1 %.
def high_frequency_share(w, dt=0.01, cutoff_hz=10.0):
    spec = np.abs(np.fft.rfft(w - w.mean())) ** 2
    f = np.fft.rfftfreq(len(w), dt)
    return spec[f > cutoff_hz].sum() / spec.sum()


ro_det = run_episodes(ag.policy, [1.25] * 4, horizon=1000, physics="fast", seed=1, deterministic=True)
print("joint-velocity power above 10 Hz (stochastic / deterministic policy / expert):")
for j in ("hip_flexion_l", "knee_angle_l", "ankle_angle_l"):
    col = layout.QPOS[j]
    share = [np.mean([high_frequency_share(r.qvel[100:r.lengths[i], i, col]) for i in range(len(r.lengths))
                      if r.lengths[i] > 200]) for r in (ro, ro_det)]
    w_e = np.concatenate([E[a:b, n_pos + col] for a, b in segs])
    print("  %-15s %.2f / %.2f / %.3f" % (j, share[0], share[1], high_frequency_share(w_e)))
