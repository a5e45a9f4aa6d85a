"""Speed-adaptive VAIL + TRPO training loop (the paper's Methods §C), resumable and deterministic.

    python -m speedpaper.train --name optimal --speed-ratio 0.5 --curriculum progressive
    python -m speedpaper.train --config runs/optimal/config.json --resume

One epoch = ``steps_per_epoch`` env steps at one target speed chosen by the curriculum. Every
``steps_per_fit`` steps (collected from ``num_envs`` batched environments, ``steps_per_fit / num_envs``
steps each) the learner:

1. updates the shared policy/critic observation standardizer with the batch;
2. scores every transition with the discriminator on the *next* state (the state the action led to;
   the original scored the pre-action state) and mixes  r = (1 - λ) r_disc + λ r_speed;
3. computes GAE (γ 0.99, λ_GAE 0.97) with the pre-update critic; one TRPO step; 5 critic epochs;
4. every ``disc_every``-th fit (3, as the original) trains the VAIL discriminator on the batch's
   1000 policy states vs 1000 expert states of the current target speed (1.25 m/s only for ``baseline``).

Deviations from the original, on purpose (also in the run config): episodes run on across epoch
boundaries (the target speed changes mid-episode, as it does in the chirp test) instead of restarting
every epoch; per-epoch statistics come from the training episodes (stochastic policy), and a separate
evaluation runs every ``eval_every`` epochs; the policy standardizer is updated once per fit.

The run directory holds ``config.json``, ``meta.json`` (seed, package versions, git revision),
``log.csv`` (one row per epoch), ``checkpoint.pt`` (every ``checkpoint_every`` epochs, atomic) and
``policy.pt`` (the final policy with its standardizer, for :mod:`speedpaper.pretrained`).
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import logging
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from . import layout
from .agents import Critic, GaussianPolicy, Standardizer, TRPO, VAIL, compute_gae, mix_rewards
from .checkpoint import (CheckpointError, atomic_write, git_revision, load_checkpoint, package_versions,
                         save_checkpoint, write_json)
from .curriculum import CURRICULA, Curriculum, rng_state_from_json, rng_state_to_json
from .vec_env import WalkVecEnv

log = logging.getLogger("speedpaper.train")
PROJECT_ROOT = Path(__file__).resolve().parent.parent


@dataclass
class TrainConfig:
    """All settings of a run. Defaults are the paper's configuration (optimal agent)."""

    name: str = "optimal"
    seed: int = 0
    speed_ratio: float = 0.5            # λ, weight of the speed reward
    curriculum: str = "progressive"
    baseline: bool = False              # discriminator sees only the root-speed (1.25 m/s) expert data
    speeds: tuple = layout.PAPER_SPEEDS
    epochs: int = 4000
    steps_per_epoch: int = 5000
    steps_per_fit: int = 1000
    num_envs: int = 8                   # the original steps 1 environment (1000 steps per fit)
    horizon: int = 1000
    physics: str = "faithful"
    speed_measure: str = "pelvis"
    expert_data: str | None = None      # path to an ExpertData .npz; None = the embedded default
    reference: str | None = None        # path to a ReferenceMotion .npz for resets; None = the default
    init_from: str | None = None        # warm start: an earlier run's checkpoint.pt (or exported policy.pt)
    # networks and optimisers (original_stack.md §5-§7)
    policy_hidden: tuple = (512, 256)
    critic_hidden: tuple = (512, 256)
    disc_hidden: tuple = (256, 128)
    disc_features: str = "all"          # "all" (the original) or "positions": see layout.DISC_FEATURES
    z_dim: int = 128
    std0: float = 0.5
    max_kl: float = 5e-3
    cg_iters: int = 25
    cg_damping: float = 0.1
    fvp_subsample: int = 1              # Fisher products on every k-th state (1 = all, the paper's method)
    ent_coef: float = 1e-3
    gamma: float = 0.99
    gae_lambda: float = 0.97
    critic_lr: float = 1e-4
    critic_epochs: int = 5
    critic_batch: int = 256
    disc_lr: float = 5e-5
    disc_every: int = 3
    disc_batch: int = 1000
    info_constraint: float = 0.1
    beta0: float = 0.1
    lr_beta: float = 1e-5
    # bookkeeping
    checkpoint_every: int = 10
    eval_every: int = 0                 # 0 = no separate evaluation during training
    torch_threads: int = 2
    deviations: tuple = (
        "episodes continue across epochs (target speed switches mid-episode)",
        "rewards scored on the post-action state",
        "standardizer updated once per fit",
    )

    def __post_init__(self):
        self.speeds = tuple(round(float(s), 2) for s in self.speeds)
        for name in ("policy_hidden", "critic_hidden", "disc_hidden", "deviations"):
            setattr(self, name, tuple(getattr(self, name)))
        if not 0.0 <= self.speed_ratio <= 1.0:
            raise ValueError(f"speed_ratio={self.speed_ratio}: expected a value in [0, 1]")
        if self.curriculum not in CURRICULA:
            raise ValueError(f"curriculum={self.curriculum!r}: expected one of {CURRICULA}")
        if self.steps_per_fit % self.num_envs:
            raise ValueError(f"steps_per_fit={self.steps_per_fit} must be a multiple of num_envs={self.num_envs}")
        if self.steps_per_epoch % self.steps_per_fit:
            raise ValueError(f"steps_per_epoch={self.steps_per_epoch} must be a multiple of "
                             f"steps_per_fit={self.steps_per_fit}")
        if self.disc_features not in layout.DISC_FEATURES:
            raise ValueError(f"disc_features={self.disc_features!r}: expected one of {tuple(layout.DISC_FEATURES)}")
        if self.disc_batch > self.steps_per_fit:
            raise ValueError(f"disc_batch={self.disc_batch} exceeds steps_per_fit={self.steps_per_fit}")

    def differences_from_paper(self) -> dict:
        """Settings that differ from the paper's code, ``{field: {"paper": value, "run": value}}``.

        The defaults of this class are the paper's configuration; the experiment's own variables (name, seed,
        reward ratio, curriculum, baseline, speeds, data files) and bookkeeping are not differences. Written
        into every run's meta.json and every shipped agent's JSON, so no deviation can go unrecorded; the
        reasons live in ``deviations``.
        """
        not_settings = {"name", "seed", "speed_ratio", "curriculum", "baseline", "speeds", "expert_data",
                        "reference", "init_from", "checkpoint_every", "eval_every", "torch_threads",
                        "deviations"}
        paper = {**TrainConfig().to_json(), "num_envs": 1}   # the original steps one environment
        run = self.to_json()
        return {k: {"paper": paper[k], "run": run[k]} for k in paper
                if k not in not_settings and paper[k] != run[k]}

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_json(cls, d: dict) -> "TrainConfig":
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"config: unknown keys {unknown}")
        return cls(**d)


LOG_FIELDS = ("epoch", "target_speed", "env_steps", "wall_s", "episodes", "ep_return", "ep_length", "fall_rate",
              "mean_speed", "r_disc", "r_speed", "disc_acc_policy", "disc_acc_expert", "disc_kl", "beta",
              "trpo_kl", "trpo_accepted", "entropy", "critic_loss", "eval_return", "eval_length", "eval_speed",
              "eval_lateral_speed", "eval_joint_rmse")


def resolve_input(path) -> Path:
    """An input file named in a config: as given when it exists (absolute, or relative to the working
    directory), else relative to the project root, so configs can name ``training/<run>/checkpoint.pt``
    and still work from ``notebooks/``."""
    path = Path(path)
    if path.is_absolute() or path.exists():
        return path
    rooted = PROJECT_ROOT / path
    return rooted if rooted.exists() else path


def default_expert_data(cfg: TrainConfig):
    from .synth import ExpertData, default_expert_data as build

    return ExpertData.load(cfg.expert_data) if cfg.expert_data else build()


def default_reference(cfg: TrainConfig):
    from .reference import ReferenceMotion

    if cfg.reference:
        return ReferenceMotion.load(cfg.reference)
    try:
        from .retarget import default_reference as build
    except ImportError:  # the data module is optional for the built-in fixture
        return None
    return build()


class Trainer:
    """Holds the environments, the networks and the RNGs of one run; ``run()`` trains to ``cfg.epochs``."""

    def __init__(self, cfg: TrainConfig, run_dir: str | os.PathLike, expert=None, reference=None):
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        torch.set_num_threads(cfg.torch_threads)
        torch.manual_seed(cfg.seed)
        self.torch_gen = torch.Generator().manual_seed(cfg.seed)
        self.np_rng = np.random.default_rng(cfg.seed)
        self.expert = expert if expert is not None else default_expert_data(cfg)
        missing = [s for s in (cfg.speeds if not cfg.baseline else (layout.ROOT_SPEED,))
                   if round(s, 2) not in self.expert.speeds]
        if missing:
            raise ValueError(f"expert data has no states for target speeds {missing} m/s "
                             f"(it has {list(self.expert.speeds)})")
        self.reference = reference if reference is not None else default_reference(cfg)
        self.envs = WalkVecEnv(cfg.num_envs, physics=cfg.physics, horizon=cfg.horizon,
                               reference=self.reference, speed_measure=cfg.speed_measure)
        self.obs, _ = self.envs.reset(seed=cfg.seed)
        init_gen = torch.Generator().manual_seed(cfg.seed + 1)
        self.obs_standardizer = Standardizer(layout.OBS_DIM)
        self.policy = GaussianPolicy(layout.OBS_DIM, layout.ACTION_DIM, cfg.policy_hidden, cfg.std0,
                                     standardizer=self.obs_standardizer, generator=init_gen)
        self.critic = Critic(layout.OBS_DIM, cfg.critic_hidden, standardizer=self.obs_standardizer,
                             lr=cfg.critic_lr, generator=init_gen)
        self.trpo = TRPO(self.policy, max_kl=cfg.max_kl, cg_iters=cfg.cg_iters, cg_damping=cfg.cg_damping,
                         ent_coef=cfg.ent_coef, fvp_subsample=cfg.fvp_subsample)
        self.disc_index = np.array(layout.DISC_FEATURES[cfg.disc_features])
        self.vail = VAIL(len(self.disc_index), hidden=cfg.disc_hidden, z_dim=cfg.z_dim, lr=cfg.disc_lr,
                         info_constraint=cfg.info_constraint, beta0=cfg.beta0, lr_beta=cfg.lr_beta,
                         generator=init_gen)
        self.curriculum = Curriculum(cfg.curriculum, cfg.speeds, seed=cfg.seed + 2)
        self.epoch = 0
        self.n_fits = 0
        self.env_steps = 0
        self.wall_s = 0.0
        self.ep_return = np.zeros(cfg.num_envs)
        self.ep_length = np.zeros(cfg.num_envs, dtype=np.int64)
        self.target_speed = layout.ROOT_SPEED
        self.timing = {"simulation": 0.0, "inference": 0.0, "update": 0.0}
        self._ground_truth = None  # evaluation cycles, built on the first evaluation

    # -- one fit --------------------------------------------------------------------------------------
    def collect(self, n_steps: int, epoch_stats: dict) -> dict:
        """Roll out ``n_steps`` per environment with the stochastic policy; arrays shaped (T, N, ...)."""
        T, N = n_steps, self.cfg.num_envs
        obs = np.empty((T, N, layout.OBS_DIM))
        next_obs = np.empty_like(obs)
        actions = np.empty((T, N, layout.ACTION_DIM), dtype=np.float32)
        r_speed = np.empty((T, N))
        terminated = np.empty((T, N), dtype=bool)
        truncated = np.empty((T, N), dtype=bool)
        for t in range(T):
            t0 = time.perf_counter()
            with torch.no_grad():
                a = self.policy.sample(torch.as_tensor(self.obs, dtype=torch.float32), self.torch_gen).numpy()
            t1 = time.perf_counter()
            o2, r, term, trunc, info = self.envs.step(a)
            t2 = time.perf_counter()
            self.timing["inference"] += t1 - t0
            self.timing["simulation"] += t2 - t1
            obs[t], actions[t], next_obs[t] = self.obs, a, info["final_obs"]
            r_speed[t], terminated[t], truncated[t] = r, term, trunc
            self.ep_return += r
            self.ep_length += 1
            epoch_stats["speed_sum"] += float(info["forward_velocity"].sum())
            for i in np.flatnonzero(term | trunc):
                epoch_stats["returns"].append(self.ep_return[i])
                epoch_stats["lengths"].append(self.ep_length[i])
                epoch_stats["falls"] += int(term[i])
                self.ep_return[i], self.ep_length[i] = 0.0, 0
            self.obs = o2
        self.env_steps += T * N
        return dict(obs=obs, next_obs=next_obs, actions=actions, r_speed=r_speed, terminated=terminated,
                    truncated=truncated)

    def update(self, batch: dict, expert_speed: float) -> dict:
        t0 = time.perf_counter()
        cfg = self.cfg
        T, N = batch["r_speed"].shape
        flat = lambda x: x.reshape(T * N, *x.shape[2:])  # noqa: E731
        obs_np = flat(batch["obs"])
        self.obs_standardizer.update(obs_np)
        kin_next = flat(batch["next_obs"])[:, self.disc_index]
        r_disc = self.vail.reward(kin_next, self.torch_gen).reshape(T, N)
        reward = mix_rewards(r_disc, batch["r_speed"], cfg.speed_ratio)
        obs_t = torch.as_tensor(obs_np, dtype=torch.float32)
        with torch.no_grad():
            values = self.critic.value(obs_t).numpy().reshape(T, N).astype(np.float64)
            next_values = self.critic.value(torch.as_tensor(flat(batch["next_obs"]), dtype=torch.float32)
                                            ).numpy().reshape(T, N).astype(np.float64)
        adv, v_target = compute_gae(reward, values, next_values, batch["terminated"], batch["truncated"],
                                    gamma=cfg.gamma, lam=cfg.gae_lambda)
        stats = self.trpo.update(obs_t, torch.as_tensor(flat(batch["actions"])),
                                 torch.as_tensor(flat(adv), dtype=torch.float32))
        stats["critic_loss"] = self.critic.fit(obs_t, torch.as_tensor(flat(v_target), dtype=torch.float32),
                                               epochs=cfg.critic_epochs, batch_size=cfg.critic_batch,
                                               generator=self.torch_gen)
        self.n_fits += 1
        stats["r_disc"] = float(r_disc.mean())
        stats["r_speed"] = float(batch["r_speed"].mean())
        if self.n_fits % cfg.disc_every == 0:
            expert = self.expert.states(expert_speed)
            pick = self.np_rng.choice(len(expert), size=cfg.disc_batch, replace=len(expert) < cfg.disc_batch)
            policy_pick = self.np_rng.choice(T * N, size=cfg.disc_batch, replace=False)
            d = self.vail.update(obs_np[policy_pick][:, self.disc_index], expert[pick][:, self.disc_index],
                                 self.torch_gen)
            stats.update({f"disc_{k}" if not k.startswith("disc") and k != "beta" else k: v for k, v in d.items()})
        self.timing["update"] += time.perf_counter() - t0
        return stats

    # -- epochs ---------------------------------------------------------------------------------------
    def run_epoch(self) -> dict:
        cfg = self.cfg
        t_start = time.perf_counter()
        self.target_speed = self.curriculum.next_speed()
        self.envs.set_target_speed(self.target_speed)
        self.obs[:, layout.TARGET_SPEED] = self.target_speed
        expert_speed = layout.ROOT_SPEED if cfg.baseline else self.target_speed
        epoch_stats = {"returns": [], "lengths": [], "falls": 0, "speed_sum": 0.0}
        fit_stats = []
        for _ in range(cfg.steps_per_epoch // cfg.steps_per_fit):
            batch = self.collect(cfg.steps_per_fit // cfg.num_envs, epoch_stats)
            fit_stats.append(self.update(batch, expert_speed))
        self.epoch += 1
        self.wall_s += time.perf_counter() - t_start
        mean = lambda key: float(np.nanmean([s[key] for s in fit_stats if key in s]))  \
            if any(key in s for s in fit_stats) else float("nan")  # noqa: E731
        n_eps = len(epoch_stats["returns"])
        row = {"epoch": self.epoch, "target_speed": self.target_speed, "env_steps": self.env_steps,
               "wall_s": round(self.wall_s, 3), "episodes": n_eps,
               "ep_return": float(np.mean(epoch_stats["returns"])) if n_eps else float("nan"),
               "ep_length": float(np.mean(epoch_stats["lengths"])) if n_eps else float("nan"),
               "fall_rate": epoch_stats["falls"] / n_eps if n_eps else float("nan"),
               "mean_speed": epoch_stats["speed_sum"] / cfg.steps_per_epoch,
               "r_disc": mean("r_disc"), "r_speed": mean("r_speed"),
               "disc_acc_policy": mean("disc_acc_policy"), "disc_acc_expert": mean("disc_acc_expert"),
               "disc_kl": mean("disc_kl"), "beta": float(self.vail.beta), "trpo_kl": mean("kl"),
               "trpo_accepted": mean("accepted"), "entropy": mean("entropy"), "critic_loss": mean("critic_loss")}
        if cfg.eval_every and self.epoch % cfg.eval_every == 0:
            from .evaluate import quick_evaluation

            if self._ground_truth is None:
                from .synth import ground_truth_cycles

                self._ground_truth = ground_truth_cycles(cfg.speeds, self.expert)
            row.update(quick_evaluation(self.policy, self.target_speed, cfg, self.reference, seed=self.epoch,
                                        ground_truth=self._ground_truth))
        return row

    # -- persistence ----------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {"config": self.cfg.to_json(), "epoch": self.epoch, "n_fits": self.n_fits,
                "env_steps": self.env_steps, "wall_s": self.wall_s, "target_speed": self.target_speed,
                "policy": self.policy.state_dict(), "critic": self.critic.state_dict(),
                "vail": self.vail.state_dict(), "curriculum": self.curriculum.state_dict(),
                "envs": {k: (torch.as_tensor(v) if isinstance(v, np.ndarray) else v)
                         for k, v in self.envs.get_state().items()},
                "obs": torch.as_tensor(self.obs), "ep_return": torch.as_tensor(self.ep_return),
                "ep_length": torch.as_tensor(self.ep_length),
                "rng": {"torch_global": torch.get_rng_state(), "torch_gen": self.torch_gen.get_state(),
                        "numpy": rng_state_to_json(self.np_rng)}}

    def load_state_dict(self, state: dict) -> None:
        self.epoch, self.n_fits = int(state["epoch"]), int(state["n_fits"])
        self.env_steps, self.wall_s = int(state["env_steps"]), float(state["wall_s"])
        self.target_speed = float(state["target_speed"])
        self.policy.load_state_dict(state["policy"])
        self.critic.load_state_dict(state["critic"])
        self.vail.load_state_dict(state["vail"])
        self.curriculum.load_state_dict(state["curriculum"])
        self.envs.set_state({k: (v.numpy() if isinstance(v, torch.Tensor) else v) for k, v in state["envs"].items()})
        self.obs = state["obs"].numpy().copy()
        self.ep_return = state["ep_return"].numpy().copy()
        self.ep_length = state["ep_length"].numpy().copy()
        torch.set_rng_state(state["rng"]["torch_global"])
        self.torch_gen.set_state(state["rng"]["torch_gen"])
        rng_state_from_json(self.np_rng, state["rng"]["numpy"])

    def warm_start(self, path) -> dict:
        """Start from an earlier run: the policy with its observation standardizer and learned std always; the
        critic and the discriminator (with their Adam states, beta and D's standardizer) when ``path`` is a
        training checkpoint. RNGs, curriculum, counters and the environments start fresh; ``std0`` is not
        applied. Returns what was loaded and from which epoch."""
        path = resolve_input(path)
        state = load_checkpoint(path)
        source = state.get("config", {})
        ours = self.cfg.to_json()
        for part, field_name in (("policy", "policy_hidden"), ("critic", "critic_hidden"), ("vail", "disc_hidden"),
                                 ("vail", "z_dim")):
            theirs = source.get(field_name)
            if part in state and theirs is not None and theirs != ours[field_name]:
                raise CheckpointError(f"{path}: init_from has {field_name}={theirs}, this run "
                                      f"{ours[field_name]}; warm starts need the same network sizes")
        if "policy" not in state:
            raise CheckpointError(f"{path}: init_from holds no 'policy' (expected a checkpoint.pt or policy.pt)")
        loaded = ["policy"]
        self.policy.load_state_dict(state["policy"])
        if "critic" in state:
            self.critic.load_state_dict(state["critic"])
            loaded.append("critic")
        if "vail" in state:
            self.vail.load_state_dict(state["vail"])
            loaded.append("vail")
        return {"path": str(path), "epoch": int(state.get("epoch", 0)), "env_steps": int(state.get("env_steps", 0)),
                "loaded": loaded}

    def save(self) -> None:
        save_checkpoint(self.run_dir / "checkpoint.pt", self.state_dict())
        export_policy(self, self.run_dir / "policy.pt")

    def run(self, progress: bool = True, on_epoch=None, bar_position: int | None = None) -> None:
        """Train to ``cfg.epochs``, checkpointing every ``cfg.checkpoint_every`` epochs; ``on_epoch(row)`` is
        called after each epoch with its log row (an overall progress bar hangs on it)."""
        from tqdm.auto import tqdm

        cfg = self.cfg
        bar = tqdm(total=cfg.epochs, initial=self.epoch, desc=cfg.name, unit="epoch", disable=not progress,
                   dynamic_ncols=True, position=bar_position, leave=bar_position is None)
        try:
            while self.epoch < cfg.epochs:
                try:
                    row = self.run_epoch()
                except FloatingPointError as exc:
                    raise TrainingDiverged(
                        f"run {cfg.name!r}: non-finite values in epoch {self.epoch + 1} ({exc}); the last good "
                        f"checkpoint (epoch {last_checkpoint_epoch(self.run_dir)}) is kept in {self.run_dir}") from exc
                append_log(self.run_dir / "log.csv", row)
                bar.update(1)
                bar.set_postfix(v=f"{row['target_speed']:.2f}", len=f"{row['ep_length']:.0f}",
                                speed=f"{row['mean_speed']:.2f}", refresh=False)
                if self.epoch % cfg.checkpoint_every == 0 or self.epoch == cfg.epochs:
                    self.save()
                if on_epoch is not None:
                    on_epoch(row)
        finally:
            bar.close()
            self.envs.close()


class TrainingDiverged(RuntimeError):
    pass


def export_policy(trainer: Trainer, path) -> None:
    """The policy with its standardizer and the run config, loadable by :func:`speedpaper.pretrained.load`."""
    state = {"config": trainer.cfg.to_json(), "epoch": trainer.epoch, "env_steps": trainer.env_steps,
             "policy": trainer.policy.state_dict()}
    save_checkpoint(path, state)


def last_checkpoint_epoch(run_dir) -> int | None:
    path = Path(run_dir) / "checkpoint.pt"
    if not path.exists():
        return None
    try:
        return int(load_checkpoint(path)["epoch"])
    except CheckpointError:
        return None


def append_log(path: Path, row: dict) -> None:
    new = not path.exists()
    with open(path, "a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=LOG_FIELDS, extrasaction="ignore")
        if new:
            w.writeheader()
        w.writerow({k: row.get(k, "") for k in LOG_FIELDS})


def truncate_log(path: Path, epoch: int) -> None:
    """Drop log rows after ``epoch`` (rows a killed run wrote after its last checkpoint)."""
    if not path.exists():
        return
    with open(path, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if int(r["epoch"]) <= epoch]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=LOG_FIELDS)
    w.writeheader()
    w.writerows(rows)
    atomic_write(path, lambda tmp: Path(tmp).write_text(buf.getvalue()))


def open_run(cfg: TrainConfig, run_dir, resume: bool = False, expert=None, reference=None) -> Trainer:
    """Create a new run directory, or resume the one there (``resume=True``), and return its trainer."""
    run_dir = Path(run_dir)
    ckpt = run_dir / "checkpoint.pt"
    if resume:
        state = load_checkpoint(ckpt, expected_config=cfg.to_json(), defaults=TrainConfig().to_json())
        trainer = Trainer(cfg, run_dir, expert=expert, reference=reference)
        trainer.load_state_dict(state)
        truncate_log(run_dir / "log.csv", trainer.epoch)
        log.info("resumed %s at epoch %d", run_dir, trainer.epoch)
        return trainer
    if ckpt.exists() or (run_dir / "log.csv").exists():
        raise CheckpointError(f"{run_dir} already holds a run; pass --resume to continue it or choose another "
                              "run directory")
    trainer = Trainer(cfg, run_dir, expert=expert, reference=reference)
    try:
        warm = trainer.warm_start(cfg.init_from) if cfg.init_from else None
    except Exception:
        trainer.envs.close()
        raise
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json(run_dir / "config.json", cfg.to_json())
    write_json(run_dir / "meta.json", {"seed": cfg.seed, "versions": package_versions(), "git": git_revision(),
                                       "torch_threads": cfg.torch_threads, "cpu_count": os.cpu_count(),
                                       "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                                       "differences_from_paper": cfg.differences_from_paper(),
                                       "deviations": list(cfg.deviations), "warm_start": warm})
    return trainer


def train(cfg: TrainConfig, run_dir, resume: bool = False, progress: bool = True, **kwargs) -> Trainer:
    trainer = open_run(cfg, run_dir, resume=resume, **kwargs)
    trainer.run(progress=progress)
    return trainer


# -- benchmark -------------------------------------------------------------------------------------------
def matmul_gflops(threads: int, m: int = 1000, k: int = 512, n: int = 256, repeats: int = 200) -> float:
    """Sustained float32 matrix-multiply rate (GFLOP/s) of (m, k) @ (k, n) with ``threads`` torch threads."""
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        a, b = torch.randn(m, k), torch.randn(k, n)
        for _ in range(10):
            a @ b
        t0 = time.perf_counter()
        for _ in range(repeats):
            a @ b
        return 2.0 * m * k * n * repeats / (time.perf_counter() - t0) / 1e9
    finally:
        torch.set_num_threads(before)


def bench_update(physics: str = "fast", num_envs: int = 20, fvp_subsample: int = 5, fits: int = 15) -> None:
    """Time one fit (TRPO + critic + discriminator) and compare it with its arithmetic floor (agents.cost)."""
    import tempfile

    from .agents.cost import fit_macs

    cfg = TrainConfig(name="bench-update", physics=physics, num_envs=num_envs, fvp_subsample=fvp_subsample,
                      checkpoint_every=1000)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = open_run(cfg, tmp)
        stats = {"returns": [], "lengths": [], "falls": 0, "speed_sum": 0.0}
        batch = trainer.collect(cfg.steps_per_fit // cfg.num_envs, stats)
        trainer.update(batch, layout.ROOT_SPEED)  # warm-up
        t0 = time.perf_counter()
        for _ in range(fits):
            trainer.update(batch, layout.ROOT_SPEED)
        per_fit = (time.perf_counter() - t0) / fits
        trainer.envs.close()
    macs = fit_macs(cfg)
    rates = {t: matmul_gflops(t) for t in sorted({1, cfg.torch_threads})}
    best = max(rates.values())
    print(f"# one fit of {cfg.steps_per_fit} steps: paper networks, cg_iters={cfg.cg_iters}, "
          f"critic_epochs={cfg.critic_epochs}, fvp_subsample={fvp_subsample}, torch threads={cfg.torch_threads}")
    print(f"{'component':<18s} {'GFLOP':>8s}")
    for k, v in macs.items():
        print(f"{k:<18s} {2 * v / 1e9:8.3f}")
    for t, r in rates.items():
        print(f"sustained matmul (1000x512 @ 512x256), {t} thread(s): {r:6.1f} GFLOP/s")
    floor = 2 * (macs["total"] - macs["inference"]) / 1e9 / best
    print(f"update per fit: measured {per_fit * 1e3:7.1f} ms, arithmetic floor {floor * 1e3:7.1f} ms "
          f"(measured / floor = {per_fit / floor:4.2f})")


def bench_train_epoch(physics: str = "faithful", num_envs: int = 8, fvp_subsample: int = 1, expert=None,
                      reference=None) -> None:
    """One epoch of 5000 steps with the paper's networks; prints env-steps/s and the time split."""
    import tempfile

    from .bench import vec_env_rate

    cfg = TrainConfig(name=f"bench-{physics}", physics=physics, epochs=2, num_envs=num_envs, checkpoint_every=1000,
                      fvp_subsample=fvp_subsample)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = open_run(cfg, tmp, expert=expert, reference=reference)
        trainer.run_epoch()  # warm-up (first discriminator/TRPO calls, allocator)
        trainer.timing = {k: 0.0 for k in trainer.timing}
        t0 = time.perf_counter()
        trainer.run_epoch()
        wall = time.perf_counter() - t0
        trainer.envs.close()
    raw = vec_env_rate(physics, num_envs, total_steps=5000)
    print(f"# one training epoch, {cfg.steps_per_epoch} env steps, physics={physics}, num_envs={num_envs}, "
          f"fvp_subsample={fvp_subsample}, torch threads={cfg.torch_threads}")
    print(f"training wall time      {wall:8.2f} s   {cfg.steps_per_epoch / wall:8.0f} env-steps/s")
    for k, v in trainer.timing.items():
        print(f"  {k:<20s}  {v:8.2f} s   {100 * v / wall:5.1f} %")
    print(f"batched simulation alone            {raw:8.0f} env-steps/s (same N, same cores)")


# -- command line ----------------------------------------------------------------------------------------
def _parse(argv=None):
    p = argparse.ArgumentParser(prog="python -m speedpaper.train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", help="JSON config file (flags given explicitly override it)")
    p.add_argument("--run-dir", help="run directory (default runs/<name>)")
    p.add_argument("--resume", action="store_true", help="continue the run in --run-dir from its checkpoint")
    p.add_argument("--no-progress", action="store_true")
    for f in dataclasses.fields(TrainConfig):
        if f.name == "deviations":
            continue
        flag = "--" + f.name.replace("_", "-")
        default = f.default if f.default is not dataclasses.MISSING else None
        if isinstance(default, bool):
            p.add_argument(flag, type=lambda s: s.lower() in ("1", "true", "yes"), default=None, metavar="BOOL")
        elif isinstance(default, tuple):
            p.add_argument(flag, type=float if f.name == "speeds" else int, nargs="+", default=None)
        elif default is None:
            p.add_argument(flag, default=None)
        else:
            p.add_argument(flag, type=type(default), default=None)
    return p.parse_args(argv)


def main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    args = _parse(argv)
    values = {}
    if args.config:
        with open(args.config) as fh:
            values.update(json.load(fh))
    for f in dataclasses.fields(TrainConfig):
        v = getattr(args, f.name, None)
        if v is not None:
            values[f.name] = v
    cfg = TrainConfig.from_json(values) if values else TrainConfig()
    run_dir = args.run_dir or os.path.join("runs", cfg.name)
    try:
        train(cfg, run_dir, resume=args.resume, progress=not args.no_progress)
    except (CheckpointError, TrainingDiverged, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
