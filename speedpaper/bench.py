"""Benchmarks that print numbers (never timed assertions in tests).

    python -m speedpaper.bench env      # physics and environment throughput, both physics profiles
    python -m speedpaper.bench physics  # how far `fast` diverges from `faithful` (replay and open loop)
    python -m speedpaper.bench train    # one training epoch of 5000 steps, time split
    python -m speedpaper.bench update   # one fit's update time against its arithmetic floor
    python -m speedpaper.bench profiles --policy runs/optimal/policy.pt   # same policy, both profiles
    python -m speedpaper.bench noise    # zero-mean policies of several stds: steps to fall, time at joint limits

All rates are measured side by side in one process on this machine; ratios are against the
single-core raw ``mj_step`` ceiling of the same model and profile (one env step = n_substeps mj_steps).
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import mujoco
import numpy as np

from . import layout, task
from .model import PROFILES, load_model
from .reference import builtin_reference


def _walking_states(n: int, seed: int = 0):
    ref = builtin_reference()
    rng = np.random.default_rng(seed)
    idx = rng.integers(len(ref), size=n)
    return ref.qpos[idx], ref.qvel[idx]


def raw_mj_step_rate(profile: str, n_steps: int = 20000) -> float:
    """Single-core mj_step/s from reference states, zero control, restarted every 200 steps."""
    model = load_model(profile)
    data = mujoco.MjData(model)
    qpos, qvel = _walking_states(n_steps // 200 + 1)
    t = 0.0
    for k in range(n_steps // 200):
        task.reset_state(model, data, qpos[k], qvel[k])
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, nstep=200)
        t += time.perf_counter() - t0
    return (n_steps // 200) * 200 / t


def single_env_rate(profile: str, n_steps: int = 2000) -> float:
    from .env import WalkEnv

    env = WalkEnv(physics=profile)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, size=(n_steps, layout.ACTION_DIM))
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return n_steps / (time.perf_counter() - t0)


def vec_env_rate(profile: str, num_envs: int, total_steps: int = 4000) -> float:
    from .vec_env import WalkVecEnv

    env = WalkVecEnv(num_envs, physics=profile)
    env.reset(seed=0)
    n_iter = max(1, total_steps // num_envs)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, size=(n_iter, num_envs, layout.ACTION_DIM))
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    rate = n_iter * num_envs / (time.perf_counter() - t0)
    env.close()
    return rate


def rollout_rate(profile: str, num_envs: int, n_control: int = 60) -> float:
    """Bare ``mujoco.rollout`` on all cores, one call per control step (the batched physics ceiling)."""
    from mujoco import rollout

    model = load_model(profile)
    n_sub = PROFILES[profile].n_substeps
    nthread = os.cpu_count() or 1
    datas = [mujoco.MjData(model) for _ in range(nthread)]
    qpos, qvel = _walking_states(num_envs)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros((num_envs, mujoco.mj_stateSize(model, spec)))
    for i in range(num_envs):
        task.reset_state(model, datas[0], qpos[i], qvel[i])
        mujoco.mj_getState(model, datas[0], state[i], spec)
    ctrl = np.zeros((num_envs, n_sub, model.nu))
    with rollout.Rollout(nthread=nthread) as r:
        t0 = time.perf_counter()
        for _ in range(n_control):
            out, _ = r.rollout(model, datas, state, ctrl)
            state = out[:, -1, :].copy()
        return n_control * num_envs / (time.perf_counter() - t0)


def bench_env(sizes=(1, 8, 32, 64)) -> None:
    print(f"# speedpaper env benchmark  ({platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"mujoco {mujoco.__version__})")
    print(f"{'profile':<9} {'measure':<34} {'rate':>12} {'x raw ceiling':>14}")
    for profile in PROFILES:
        n_sub = PROFILES[profile].n_substeps
        raw = raw_mj_step_rate(profile)
        ceiling = raw / n_sub
        rows = [("raw mj_step/s (1 core)", raw, None),
                ("raw ceiling env-steps/s (1 core)", ceiling, 1.0),
                ("single env steps/s", single_env_rate(profile), None)]
        for n in sizes:
            rows.append((f"batched env-steps/s N={n}", vec_env_rate(profile, n), None))
        for n in (32, 64):
            rows.append((f"mujoco.rollout env-steps/s N={n}", rollout_rate(profile, n), None))
        for name, rate, ratio in rows:
            ratio = rate / ceiling if ratio is None and "mj_step" not in name else ratio
            ratio_s = f"{ratio:14.2f}" if ratio is not None else " " * 14
            print(f"{profile:<9} {name:<34} {rate:12.0f} {ratio_s}")


def bench_physics(n_steps: int = 100, seed: int = 0) -> None:
    """Divergence of `fast` from `faithful`: open-loop torques from a reference state, and a replay."""
    from .env import WalkEnv

    ref = builtin_reference()
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-0.3, 0.3, size=(n_steps, layout.ACTION_DIM))
    print("# fast vs faithful physics: max |difference| of observed joint angles (rad) after k control steps")
    envs = {p: WalkEnv(physics=p, reference=ref) for p in PROFILES}
    for p, e in envs.items():
        e.reset(seed=seed)
    obs = {p: [] for p in envs}
    for a in actions:
        for p, e in envs.items():
            o, _, term, _, _ = e.step(a)
            obs[p].append(o)
    a_, b_ = np.array(obs["faithful"]), np.array(obs["fast"])
    angles = slice(layout.OBS["q_pelvis_tilt"], layout.OBS["dq_pelvis_tx"])
    for k in (1, 5, 10, 25, 50, 100):
        if k <= n_steps:
            d = np.abs(a_[k - 1, angles] - b_[k - 1, angles]).max()
            dh = abs(a_[k - 1, 0] - b_[k - 1, 0])
            print(f"open loop   k={k:<4d} joint angles {d:.2e} rad   pelvis height {dh:.2e} m")
    # Replay: hold each reference state's qpos, step one control step with zero torque, compare the outcome.
    sims = {p: (e.model, e.data) for p, e in envs.items()}  # already compiled above
    diffs = []
    for i in range(0, len(ref) - 1, 5):
        outs = []
        for p, (m, d) in sims.items():
            task.reset_state(m, d, ref.qpos[i], ref.qvel[i])
            task.step_physics(m, d, np.zeros(layout.ACTION_DIM), PROFILES[p].n_substeps)
            outs.append(d.qpos.copy())
        diffs.append(np.abs(outs[0][3:] - outs[1][3:]).max())
    print(f"replay      one step from {len(diffs)} reference states: max |dq| angles {np.max(diffs):.2e} rad, "
          f"median {np.median(diffs):.2e} rad")


def bench_profiles(policy_path: str, episodes: int = 24, speeds=(0.85, 1.25, 1.65), horizon: int = 1000,
                   seeds=(0, 1, 2)) -> None:
    """The same trained policy under both physics profiles: episode length, fall rate, speed (mean ± SD
    over ``seeds`` batches of ``episodes`` episodes per speed). Decides whether `fast` may stand in for
    `faithful` in training."""
    from .evaluate import run_episodes
    from .pretrained import load_file
    from .retarget import default_reference

    agent = load_file(policy_path)
    ref = default_reference()
    print(f"# policy {policy_path} (epoch {agent.epoch}, {agent.env_steps} env steps, trained with "
          f"physics={agent.config.get('physics')}); {episodes} stochastic episodes per speed and seed")
    print(f"{'profile':<9} {'speed':>6} {'length (steps)':>18} {'fall rate':>14} {'mean speed (m/s)':>18}")
    for v in speeds:
        for profile in PROFILES:
            rows = []
            for seed in seeds:
                ro = run_episodes(agent.policy, np.full(episodes, v), horizon=horizon, physics=profile,
                                  reference=ref, seed=seed)
                speed = np.concatenate([ro.speed[:ro.lengths[i], i] for i in range(episodes)]).mean()
                rows.append((ro.lengths.mean(), ro.fell.mean(), speed))
            m, sd = np.mean(rows, axis=0), np.std(rows, axis=0, ddof=1)
            print(f"{profile:<9} {v:6.2f} {m[0]:10.1f} ± {sd[0]:5.1f} {m[1]:8.2f} ± {sd[1]:4.2f} "
                  f"{m[2]:10.3f} ± {sd[2]:5.3f}")


def time_at_joint_limits(model: mujoco.MjModel, positions: np.ndarray, tol: float = 0.02) -> dict:
    """Fraction of rows of ``positions`` (T, 17: the observation's joint positions, layout.OBS_NAMES order) within
    ``tol`` x range of a limited joint's stop, or beyond it, per joint name."""
    out = {}
    for i, name in enumerate(layout.OBS_NAMES[:layout.KINEMATIC_OBS_DIM - layout.NV]):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name[2:])
        if j < 0 or not model.jnt_limited[j]:
            continue
        lo, hi = model.jnt_range[j]
        x = positions[:, i]
        out[name[2:]] = float(np.mean((x <= lo + tol * (hi - lo)) | (x >= hi - tol * (hi - lo))))
    return out


def bench_noise(stds=(0.5, 0.2, 0.1, 0.0), episodes: int = 60, physics: str = "fast") -> None:
    """Zero-mean Gaussian policies of each std (ctrl units) from reference states: mean steps to a fall and the
    time knees and ankles spend on their stops (what exploration noise alone does to the body)."""
    from .env import WalkEnv

    model = load_model(physics)
    print(f"# zero-mean policy, {episodes} episodes of <= 200 steps from reference states, physics={physics}")
    for std in stds:
        env = WalkEnv(physics=physics)
        rng = np.random.default_rng(0)
        lengths, positions = [], []
        for ep in range(episodes):
            env.reset(seed=ep)
            for t in range(200):
                obs, _, terminated, _, _ = env.step(rng.normal(0.0, std, layout.ACTION_DIM) if std else
                                                    np.zeros(layout.ACTION_DIM))
                positions.append(obs[:layout.KINEMATIC_OBS_DIM - layout.NV])
                if terminated:
                    break
            lengths.append(t + 1)
        env.close()
        at = time_at_joint_limits(model, np.array(positions))
        print(f"std {std:4.2f}: steps to fall {np.mean(lengths):5.1f}; time at limits " +
              ", ".join(f"{k} {at[k]:.2f}" for k in ("knee_angle_r", "ankle_angle_r", "knee_angle_l", "ankle_angle_l")))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m speedpaper.bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", choices=["env", "physics", "train", "update", "profiles", "noise"])
    parser.add_argument("--physics", default="faithful", help="profile for `train` and `update`")
    parser.add_argument("--num-envs", type=int, default=None, help="batched envs for `train` (8) and `update` (20)")
    parser.add_argument("--fvp-subsample", type=int, default=None,
                        help="Fisher products on every k-th state, for `train` (1) and `update` (5)")
    parser.add_argument("--policy", help="exported policy (.pt) for `profiles`")
    args = parser.parse_args(argv)
    if args.what == "env":
        bench_env()
    elif args.what == "physics":
        bench_physics()
    elif args.what == "noise":
        bench_noise()
    elif args.what == "profiles":
        if not args.policy:
            parser.error("profiles needs --policy PATH (e.g. runs/optimal/policy.pt)")
        bench_profiles(args.policy)
    elif args.what == "update":
        from .train import bench_update

        bench_update(args.physics, num_envs=args.num_envs or 20, fvp_subsample=args.fvp_subsample or 5)
    else:
        from .train import bench_train_epoch

        bench_train_epoch(args.physics, num_envs=args.num_envs or 8, fvp_subsample=args.fvp_subsample or 1)


if __name__ == "__main__":
    main()
