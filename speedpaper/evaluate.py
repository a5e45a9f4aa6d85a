"""Evaluation of a trained policy, by the paper's protocol (Methods §D).

At each target speed: ``trials`` × ``episodes`` episodes of at most ``horizon`` steps with the stochastic
policy (as the paper), all run in one batched simulation. Per trial and speed we record the fall rate,
the mean forward speed over all steps, and the left-leg sagittal joint angles (hip flexion, knee, ankle,
degrees, biomechanics convention: flexion / dorsiflexion positive), segmented into gait cycles at the
local minima of the hip flexion angle (strides < 60 steps discarded; their durations give the stride time, s),
resampled and averaged (the mean cycle's peak-to-peak range is each joint's range of motion, deg); the mean
cycle is compared with the synthetic expert cycle at that speed (RMSE in degrees, R²). Speed tracking
compares the 13 targets with the measured means (RMSE m/s, R²). Trial-level numbers are then reported
as mean ± SD over the trials.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import torch

from . import layout, metrics
from .model import get_profile as physics_profile
from .vec_env import WalkVecEnv

EVAL_JOINTS = ("hip_flexion", "knee_angle", "ankle_angle")
N_POINTS = 101  # resampled cycle length (0..100 % of the gait cycle)


@dataclass
class Rollouts:
    """Batched episodes, time-major. qpos/qvel (T, N, 19), actions (T, N, 13), speed (T, N) m/s,
    alive (T, N) bool (False after the episode ended), lengths (N,), fell (N,) bool, targets (T, N)."""

    qpos: np.ndarray
    qvel: np.ndarray
    actions: np.ndarray
    speed: np.ndarray
    alive: np.ndarray
    lengths: np.ndarray
    fell: np.ndarray
    targets: np.ndarray


def run_episodes(policy, target_speeds, horizon: int = 1000, physics: str = "faithful", reference=None,
                 seed: int = 0, deterministic: bool = False, speed_schedule=None,
                 speed_measure: str = "pelvis") -> Rollouts:
    """One episode per entry of ``target_speeds`` (N,), all in parallel, each until a fall or ``horizon``.

    ``speed_schedule(t_seconds) -> (N,)`` optionally changes the commanded speed every step (chirp test).
    """
    targets0 = np.asarray(target_speeds, dtype=np.float64)
    n = len(targets0)
    env = WalkVecEnv(n, target_speed=float(targets0[0]), physics=physics, horizon=horizon, reference=reference,
                     speed_measure=speed_measure)
    env.set_target_speed(targets0)
    obs, _ = env.reset(seed=seed)
    gen = torch.Generator().manual_seed(seed)
    T = horizon
    out = {k: np.zeros((T, n, d)) for k, d in (("qpos", layout.NQ), ("qvel", layout.NV),
                                               ("actions", layout.ACTION_DIM))}
    speed = np.zeros((T, n))
    targets = np.zeros((T, n))
    alive = np.zeros((T, n), dtype=bool)
    running = np.ones(n, dtype=bool)
    fell = np.zeros(n, dtype=bool)
    lengths = np.zeros(n, dtype=np.int64)
    try:
        for t in range(T):
            if speed_schedule is not None:
                env.set_target_speed(speed_schedule(t * env.profile.control_dt))
                obs[:, layout.TARGET_SPEED] = env.target_speed
            targets[t] = env.target_speed
            with torch.no_grad():
                obs_t = torch.as_tensor(obs, dtype=torch.float32)
                a = (policy.mean(obs_t) if deterministic else policy.sample(obs_t, gen)).numpy()
            obs, _, term, trunc, info = env.step(a)
            final = info["final_obs"]
            alive[t] = running
            out["qpos"][t, :, 2:] = final[:, :17]
            out["qvel"][t] = final[:, 17:36]
            out["actions"][t] = a
            speed[t] = info["forward_velocity"]
            lengths += running
            fell |= running & term
            running &= ~(term | trunc)
            if not running.any():
                T = t + 1
                break
    finally:
        env.close()
    return Rollouts(out["qpos"][:T], out["qvel"][:T], out["actions"][:T], speed[:T], alive[:T], lengths, fell,
                    targets[:T])


def joint_angles_deg(qpos: np.ndarray, side: str = "l") -> dict[str, np.ndarray]:
    """Sagittal joint angles of one leg in degrees, biomechanics convention, from qpos (..., 19)."""
    return {j: np.degrees(metrics.to_biomech_convention(j, qpos[..., layout.QPOS[f"{j}_{side}"]]))
            for j in EVAL_JOINTS}


#: Minimum stride (control steps) when counting *every* hip-minimum cycle, whatever the paper's 60-step filter
#: keeps: the cadence an agent really walks at (minima still need ``metrics.segment_cycles``' prominence and
#: 40-step distance, so this cannot go below 0.4 s).
ALL_STRIDES_MIN_LENGTH = 2


def episode_strides(rollouts: Rollouts, i: int, side: str = "l", min_length: int = 60) -> list[tuple[int, int]]:
    """Gait cycles ``(start, stop)`` (control steps) of episode ``i``, cut at ``side``'s hip-flexion minima."""
    L = int(rollouts.lengths[i])
    if L < 2 * min_length:
        return []
    hip = joint_angles_deg(rollouts.qpos[:L, i], side)["hip_flexion"]
    return list(metrics.segment_cycles(hip, min_length=min_length))


def episode_cycles(rollouts: Rollouts, i: int, side: str = "l", min_length: int = 60, strides=None
                   ) -> dict[str, np.ndarray]:
    """Resampled gait cycles (n_cycles, N_POINTS) per joint, in degrees, of episode ``i`` (``strides``: its
    :func:`episode_strides` if already computed)."""
    cycles = episode_strides(rollouts, i, side, min_length) if strides is None else strides
    if not cycles:
        return {j: np.zeros((0, N_POINTS)) for j in EVAL_JOINTS}
    angles = joint_angles_deg(rollouts.qpos[:int(rollouts.lengths[i]), i], side)
    return {j: metrics.resample_cycles(angles[j], cycles, N_POINTS) for j in EVAL_JOINTS}


def stride_times(rollouts: Rollouts, episodes, control_dt: float, side: str = "l", min_length: int = 60,
                 strides: dict | None = None) -> np.ndarray:
    """Durations (s) of every valid stride of ``episodes``: cycle length in control steps × ``control_dt``
    (``strides``: ``{episode: episode_strides(...)}`` if already computed)."""
    strides = strides or {i: episode_strides(rollouts, i, side, min_length) for i in episodes}
    return np.array([(e - s) * control_dt for i in episodes for s, e in strides[i]])


def range_of_motion(cycle: dict) -> dict:
    """Peak-to-peak range (deg) of each joint's mean cycle, ``{joint: (N_POINTS,) deg}`` → ``{joint: deg}``."""
    return {j: float(np.ptp(c)) for j, c in cycle.items()}


def mean_cycle(rollouts: Rollouts, episodes, side: str = "l", min_length: int = 60, strides: dict | None = None
               ) -> tuple[dict[str, np.ndarray] | None, int]:
    """(mean resampled gait cycle per joint in degrees, number of strides) over ``episodes``; None without one.
    ``strides``: ``{episode: episode_strides(...)}`` if already computed."""
    strides = strides or {}
    cyc = [episode_cycles(rollouts, i, side, min_length, strides.get(i)) for i in episodes]
    stacked = {j: np.concatenate([c[j] for c in cyc]) for j in EVAL_JOINTS}
    n = len(stacked["hip_flexion"])
    return ({j: stacked[j].mean(axis=0) for j in EVAL_JOINTS} if n else None), n


@dataclass
class Evaluation:
    """``per_speed``: one row per (trial, speed); ``per_trial``: one row per trial; ``summary``: mean ± SD."""

    per_speed: pd.DataFrame
    per_trial: pd.DataFrame
    mean_cycles: dict = field(default_factory=dict)  # (trial, speed) -> {joint: (N_POINTS,) deg}

    def summary(self) -> pd.DataFrame:
        cols = ["speed_rmse", "speed_r2", "joint_rmse", "joint_r2", "fall_rate", "speeds_walking"]
        return pd.DataFrame({"mean": self.per_trial[cols].mean(), "sd": self.per_trial[cols].std(ddof=1)})


def evaluate_policy(policy, ground_truth: dict, speeds=layout.PAPER_SPEEDS, trials: int = 5, episodes: int = 3,
                    horizon: int = 1000, physics: str = "faithful", reference=None, seed: int = 0,
                    min_stride: int = 60, side: str = "l", speed_measure: str = "pelvis") -> Evaluation:
    """The paper's protocol. ``ground_truth[speed][joint]`` is the synthetic mean cycle in degrees.

    ``speed_measure`` is passed to :func:`run_episodes` (use the agent's training setting)."""
    speeds = tuple(round(float(s), 2) for s in speeds)
    dt = physics_profile(physics).control_dt
    rows, trial_rows, mean_cycles = [], [], {}
    for trial in range(trials):
        targets = np.repeat(speeds, episodes)
        ro = run_episodes(policy, targets, horizon=horizon, physics=physics, reference=reference,
                          seed=seed + 1000 * trial, speed_measure=speed_measure)
        measured = []
        for k, v in enumerate(speeds):
            idx = range(k * episodes, (k + 1) * episodes)
            steps = np.concatenate([ro.speed[:ro.lengths[i], i] for i in idx])
            measured.append(float(steps.mean()))
            strides = {i: episode_strides(ro, i, side, min_stride) for i in idx}
            agent, n_cycles = mean_cycle(ro, idx, side, min_stride, strides)
            durations = stride_times(ro, idx, dt, side, min_stride, strides)
            strides_all = {i: episode_strides(ro, i, side, ALL_STRIDES_MIN_LENGTH) for i in idx}
            every = stride_times(ro, idx, dt, side, ALL_STRIDES_MIN_LENGTH, strides_all)
            row = {"trial": trial, "target_speed": v, "measured_speed": measured[-1],
                   "fall_rate": float(np.mean([ro.fell[i] for i in idx])),
                   "mean_length": float(np.mean([ro.lengths[i] for i in idx])), "n_cycles": n_cycles,
                   "stride_time_s": float(durations.mean()) if len(durations) else np.nan,
                   "n_cycles_all": len(every),
                   "stride_time_all_s": float(np.median(every)) if len(every) else np.nan}
            if n_cycles:
                row.update({f"rom_{j}": r for j, r in range_of_motion(agent).items()})
            if n_cycles and v in ground_truth:
                mean_cycles[(trial, v)] = agent
                cmp = metrics.compare_joint_curves(agent, ground_truth[v], joints=EVAL_JOINTS)
                row.update({f"rmse_{j}": cmp.rmse[j] for j in EVAL_JOINTS})
                row.update({f"r2_{j}": cmp.r2[j] for j in EVAL_JOINTS})
                row.update(joint_rmse=cmp.mean_rmse, joint_r2=cmp.mean_r2)
            if len(every) and v in ground_truth:
                agent_all, _ = mean_cycle(ro, idx, side, ALL_STRIDES_MIN_LENGTH, strides_all)
                row["joint_rmse_all"] = metrics.compare_joint_curves(agent_all, ground_truth[v],
                                                                     joints=EVAL_JOINTS).mean_rmse
            rows.append(row)
        tr = metrics.speed_tracking(np.array(speeds), np.array(measured))
        per = pd.DataFrame([r for r in rows if r["trial"] == trial])
        walking = ((per["fall_rate"] <= 0.2) & (per["mean_length"] >= 0.8 * horizon)).sum()
        trial_rows.append({"trial": trial, "speed_rmse": tr.rmse, "speed_r2": tr.r2,
                           "joint_rmse": per["joint_rmse"].mean() if "joint_rmse" in per else np.nan,
                           "joint_r2": per["joint_r2"].mean() if "joint_r2" in per else np.nan,
                           "fall_rate": per["fall_rate"].mean(), "speeds_walking": int(walking),
                           "speeds_with_cycles": int((per["n_cycles"] > 0).sum())})
    return Evaluation(pd.DataFrame(rows), pd.DataFrame(trial_rows), mean_cycles)


def gait_shape_table(ev: Evaluation, ground_truth: dict, expert_stride_s: dict | None = None) -> pd.DataFrame:
    """Per target speed, averaged over trials: the agent's mean stride time (s) over the strides the protocol
    keeps, the median over *every* hip-minimum stride (``stride_time_all_s``, no minimum length), the fraction
    of strides kept (``kept_fraction``), the joint RMSE (deg) of the protocol's mean cycle and of the mean cycle
    over every stride (``joint_rmse_all``), and the range of motion (deg) of its mean cycle per joint; beside the
    ground truth's range of motion and (if given) the expert data's stride time ``{speed: s}``.

    A gait that shuffles shows short strides and small hip ranges; a cadence above 100 strides/min shows as
    ``stride_time_all_s`` < 0.6 s and a low ``kept_fraction`` (the paper's 60-step filter drops those strides).
    """
    per = ev.per_speed.copy()
    if "n_cycles_all" in per:
        per["kept_fraction"] = per["n_cycles"] / per["n_cycles_all"].where(per["n_cycles_all"] > 0)
    cols = (["stride_time_s", "stride_time_all_s", "kept_fraction", "joint_rmse", "joint_rmse_all"]
            + [f"rom_{j}" for j in EVAL_JOINTS])
    out = per.groupby("target_speed")[[c for c in cols if c in per]].mean()
    for j in EVAL_JOINTS:
        out[f"truth_rom_{j}"] = [float(np.ptp(ground_truth[v][j])) if v in ground_truth else np.nan
                                 for v in out.index]
    if expert_stride_s is not None:
        out["truth_stride_time_s"] = [expert_stride_s.get(v, np.nan) for v in out.index]
    return out


def quick_evaluation(policy, target_speed: float, cfg, reference, seed: int = 0, episodes: int = 4,
                     ground_truth: dict | None = None) -> dict:
    """A short stochastic evaluation during training.

    Returns eval_return (summed speed reward), eval_length (steps), eval_speed (forward, m/s),
    eval_lateral_speed (mean |lateral pelvis velocity|, m/s) and, when ``ground_truth[target_speed]`` is given,
    eval_joint_rmse: the left-leg sagittal RMSE (degrees) of the mean gait cycle against it (NaN without a
    valid stride).
    """
    ro = run_episodes(policy, np.full(episodes, target_speed), horizon=cfg.horizon, physics=cfg.physics,
                      reference=reference, seed=seed, speed_measure=cfg.speed_measure)
    from .task import speed_reward

    ret = [float(speed_reward(ro.speed[:ro.lengths[i], i], target_speed).sum()) for i in range(episodes)]
    speed = np.concatenate([ro.speed[:ro.lengths[i], i] for i in range(episodes)])
    lateral = np.concatenate([ro.qvel[:ro.lengths[i], i, layout.QPOS["pelvis_tz"]] for i in range(episodes)])
    out = {"eval_return": float(np.mean(ret)), "eval_length": float(ro.lengths.mean()),
           "eval_speed": float(speed.mean()), "eval_lateral_speed": float(np.abs(lateral).mean())}
    truth = (ground_truth or {}).get(round(float(target_speed), 2))
    if truth is not None:
        agent, _ = mean_cycle(ro, range(episodes))
        out["eval_joint_rmse"] = (float("nan") if agent is None
                                  else metrics.compare_joint_curves(agent, truth, joints=EVAL_JOINTS).mean_rmse)
    return out


def main(argv=None) -> int:
    """``python -m speedpaper.evaluate POLICY.pt`` — the paper's protocol on an exported policy, printed."""
    import argparse

    from .experiments import agent_context, gait_shape, ground_truth
    from .pretrained import load_file

    p = argparse.ArgumentParser(prog="python -m speedpaper.evaluate", description=main.__doc__)
    p.add_argument("policy", help="exported policy (.pt), e.g. runs/optimal/policy.pt")
    p.add_argument("--trials", type=int, default=5)
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--horizon", type=int, default=1000)
    p.add_argument("--speeds", type=float, nargs="+", default=list(layout.PAPER_SPEEDS))
    p.add_argument("--physics", default=None, help="default: the agent's training profile")
    args = p.parse_args(argv)
    if len(set(args.speeds)) < 2:
        p.error("--speeds: give at least two distinct target speeds (speed tracking is a fit across speeds)")
    agent = load_file(args.policy)
    ctx = agent_context(agent)
    physics = args.physics or ctx["physics"]
    ev = evaluate_policy(agent.policy, ground_truth(args.speeds), speeds=args.speeds, trials=args.trials,
                         episodes=args.episodes, horizon=args.horizon, physics=physics, reference=ctx["reference"],
                         speed_measure=ctx["speed_measure"])
    print(f"# {args.policy}: epoch {agent.epoch}, {agent.env_steps} env steps, physics {physics}, "
          f"{args.trials} trials x {args.episodes} episodes x {len(args.speeds)} speeds")
    cols = ["measured_speed", "fall_rate", "mean_length", "n_cycles", "rmse_hip_flexion", "rmse_knee_angle",
            "rmse_ankle_angle", "joint_rmse"]
    per = ev.per_speed.groupby("target_speed")[[c for c in cols if c in ev.per_speed]].mean()
    print(per.round(3).to_string())
    print("# gait shape, agent vs the synthetic expert data: stride time (s) of the kept strides and median of every "
          "stride (_all), fraction kept by the 60-step filter, joint RMSE (deg) of the protocol's mean cycle and of "
          "every stride's, range of motion (deg) of the mean cycle")
    print(gait_shape({args.policy: ev}).drop(columns="agent").set_index("target_speed").round(2).to_string())
    print(ev.summary().round(3).to_string())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
