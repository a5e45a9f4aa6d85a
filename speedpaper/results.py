"""The notebooks' results store: named agents and evaluation settings per profile.

``get_agent(name, profile)`` returns a trained agent:

* profile ``paper``: the shipped agent (``speedpaper.pretrained``) when there is one and ``retrain`` is off;
  otherwise it trains (or resumes) the paper configuration in ``runs/paper/<name>`` through
  :mod:`speedpaper.train`;
* profile ``smoke`` (CI): a tiny agent trained in seconds into ``build/smoke-agents/<name>`` and reused.

Agent names follow the paper: ``optimal`` (λ 0.5, progressive), ``random`` (λ 0.5, random curriculum),
``baseline`` (λ 0.5, progressive, discriminator sees 1.25 m/s data only) and ``ratio_<λ>`` for Table I.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from . import layout
from .train import TrainConfig

ROOT = Path(__file__).resolve().parent.parent
RATIOS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


def agent_overrides(name: str) -> dict:
    """TrainConfig fields that define the named agent."""
    if name == "optimal":
        return {"speed_ratio": 0.5, "curriculum": "progressive"}
    if name == "random":
        return {"speed_ratio": 0.5, "curriculum": "random"}
    if name == "baseline":
        return {"speed_ratio": 0.5, "curriculum": "progressive", "baseline": True}
    if name.startswith("ratio_"):
        ratio = float(name.split("_", 1)[1])
        if ratio not in RATIOS:
            raise ValueError(f"agent {name!r}: speed ratio must be one of {RATIOS}")
        return {"speed_ratio": ratio, "curriculum": "progressive"}
    raise ValueError(f"unknown agent {name!r}: expected optimal, random, baseline or ratio_<λ>")


def ratio_name(ratio: float) -> str:
    return f"ratio_{ratio:.1f}"


@dataclass(frozen=True)
class Profile:
    """Evaluation settings (and, for smoke, the tiny training budget)."""

    name: str
    speeds: tuple
    trials: int
    episodes: int
    horizon: int
    chirp_episodes: int
    chirp_duration: float
    train: dict


PROFILES = {
    # Paper budget (4000 x 5000 steps) and hyper-parameters (the original's lr_beta 1e-5 included), with the
    # speed settings of configs/optimal_fast.json: `fast` physics (same policy metrics as `faithful` within
    # their spread: `python -m speedpaper.bench profiles`), 20 batched environments, Fisher products on every
    # 5th state; one learning deviation: initial policy std 0.2 instead of 0.5 (README, "Deviations"; issue 5:
    # with 0.5 every agent leant on its joint limits and none walked).
    "paper": Profile("paper", layout.PAPER_SPEEDS, trials=5, episodes=3, horizon=1000, chirp_episodes=10,
                     chirp_duration=50.0,
                     train=dict(physics="fast", num_envs=20, fvp_subsample=5, std0=0.2, eval_every=25,
                                checkpoint_every=10)),
    "smoke": Profile("smoke", (0.85, 1.25, 1.65), trials=2, episodes=1, horizon=150, chirp_episodes=2,
                     chirp_duration=3.0,
                     train=dict(epochs=2, steps_per_epoch=400, steps_per_fit=200, num_envs=4,
                                policy_hidden=(32, 32), critic_hidden=(32, 32), disc_hidden=(32, 16), z_dim=8,
                                disc_batch=200, checkpoint_every=2, cg_iters=10, torch_threads=1)),
}


def get_profile(profile: str | None = None) -> Profile:
    profile = profile or os.environ.get("SPEEDPAPER_PROFILE", "paper")
    if profile not in PROFILES:
        raise ValueError(f"profile={profile!r}: expected one of {sorted(PROFILES)}")
    return PROFILES[profile]


def agent_config(name: str, profile: str = "paper", **overrides) -> TrainConfig:
    prof = get_profile(profile)
    return TrainConfig(name=name, **{**prof.train, **agent_overrides(name), **overrides})


def get_agent(name: str, profile: str = "paper", retrain: bool = False, progress: bool = True, **overrides):
    """A trained agent (``speedpaper.pretrained.PretrainedAgent``) for the named configuration."""
    from . import pretrained
    from .train import open_run

    prof = get_profile(profile)
    if prof.name == "paper" and not retrain and not overrides and name in pretrained.available():
        return pretrained.load(name)
    cfg = agent_config(name, prof.name, **overrides)
    base = ROOT / ("runs/paper" if prof.name == "paper" else "build/smoke-agents")
    run_dir = base / name
    export = run_dir / "policy.pt"
    import shutil

    from .checkpoint import CheckpointError, load_checkpoint

    resume = False
    if (run_dir / "checkpoint.pt").exists():
        try:
            state = load_checkpoint(run_dir / "checkpoint.pt", expected_config=cfg.to_json(),
                                    defaults=TrainConfig().to_json())
            if int(state["epoch"]) >= cfg.epochs and export.exists():
                return pretrained.load_file(export, name)
            resume = True
        except CheckpointError:
            if prof.name == "paper":
                raise  # never silently discard a long paper-profile run
    if not resume and run_dir.exists():
        shutil.rmtree(run_dir)  # a run killed before its first checkpoint, or a stale smoke agent
    trainer = open_run(cfg, run_dir, resume=resume)
    trainer.run(progress=progress)
    return pretrained.load_file(export, name)


# -- agents for `make paper`: never train for hours unless asked -----------------------------------------------
#: Measured wall time of one paper-size epoch (5000 env steps) on the 2-core reference machine:
#: the shipped optimal run (physics "fast", 20 envs, fvp_subsample 5) took 7,312 s for 4000 epochs, 1.83 s/epoch
#: (training/optimal_std0.5/log.csv, wall_s); the default RK4 physics is slower.
SECONDS_PER_EPOCH = 1.83


def canonical_agent(name: str) -> str:
    """``optimal``, ``random`` or ``baseline`` when ``name`` has the same training configuration
    (``ratio_0.5`` is ``optimal``: λ 0.5, progressive), else ``name`` itself."""
    overrides = agent_overrides(name)
    for known in ("optimal", "random", "baseline"):
        if agent_overrides(known) == overrides:
            return known
    return name


def training_hours_estimate(name: str, profile: str = "paper") -> float:
    """Rough lower bound of the training time of ``name`` on 2 CPU cores, in hours."""
    return agent_config(canonical_agent(name), profile).epochs * SECONDS_PER_EPOCH / 3600.0


def _finished_paper_run(name: str):
    """The exported policy of a finished ``runs/paper/<name>`` run (same config, all epochs), else None."""
    from . import pretrained
    from .checkpoint import CheckpointError, load_checkpoint

    cfg = agent_config(name, "paper")
    run_dir = ROOT / "runs/paper" / name
    if not ((run_dir / "checkpoint.pt").exists() and (run_dir / "policy.pt").exists()):
        return None
    try:
        state = load_checkpoint(run_dir / "checkpoint.pt", expected_config=cfg.to_json(),
                                defaults=TrainConfig().to_json())
    except CheckpointError:
        return None
    return pretrained.load_file(run_dir / "policy.pt", name) if int(state["epoch"]) >= cfg.epochs else None


def available_agent(name: str, profile: str = "paper", retrain: bool = False, progress: bool = True,
                    notice=print):
    """Like :func:`get_agent`, but in the ``paper`` profile without ``retrain`` it never starts a training run.

    Order for ``paper`` (retrain off): the shipped agent ``name`` (or its :func:`canonical_agent`), then a
    finished ``runs/paper/<name>`` run; otherwise ``notice`` gets a line saying how to train it and None is
    returned. With ``retrain`` or in the ``smoke`` profile it is :func:`get_agent` of the canonical name (so
    ``ratio_0.5`` and ``optimal`` are one agent).
    """
    from . import pretrained

    canon = canonical_agent(name)
    prof = get_profile(profile)
    if prof.name == "paper" and not retrain:
        shipped = pretrained.available()
        for n in dict.fromkeys((name, canon)):
            if n in shipped:
                return pretrained.load(n)
        done = _finished_paper_run(canon)
        if done is not None:
            return done
        if notice is not None:
            alias = f" (= {canon!r})" if canon != name else ""
            notice(f"agent {name!r}{alias} is not shipped; run `make paper RETRAIN=1` to train it "
                   f"(>= {training_hours_estimate(canon):.0f} h on 2 CPU cores)")
        return None
    return get_agent(canon, prof.name, retrain=retrain, progress=progress)
