"""The notebooks' results store: named agents and evaluation settings per profile.

``get_agent(name, profile)`` returns a trained agent:

* profile ``paper``: the shipped agent (``speedpaper.pretrained``) when there is one and ``retrain`` is off;
  otherwise it trains (or resumes) the paper configuration in ``runs/paper/<name>`` through
  :mod:`speedpaper.train`;
* profile ``smoke`` (CI): a tiny agent trained in seconds into ``build/smoke-agents/<name>`` and reused.

Agent names follow the paper: ``optimal`` (λ 0.5, progressive), ``random`` (λ 0.5, random curriculum),
``baseline`` (λ 0.5, progressive, discriminator sees 1.25 m/s data only) and ``ratio_<λ>`` for Table I.

Two stages (README, "imitation pre-training"): every agent above starts from ``imitation_1.25``, a pure
imitation run (λ 0) at 1.25 m/s with the 1.25 m/s data, trained once per profile and shared; the agent's own
run (stage 2) warm-starts from its checkpoint (``TrainConfig.init_from``). Pass ``init_from=None`` to
:func:`agent_config` for the paper's single-stage recipe.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from . import layout
from .train import TrainConfig

ROOT = Path(__file__).resolve().parent.parent
RATIOS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


#: Stage 1, shared by every agent of a profile: pure imitation (λ 0) of the 1.25 m/s data at 1.25 m/s.
PRETRAIN = "imitation_1.25"


def agent_overrides(name: str) -> dict:
    """TrainConfig fields that define the named agent."""
    if name == PRETRAIN:
        return {"speed_ratio": 0.0, "curriculum": "progressive", "baseline": True, "speeds": (layout.ROOT_SPEED,)}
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
    raise ValueError(f"unknown agent {name!r}: expected optimal, random, baseline, ratio_<λ> or {PRETRAIN}")


def ratio_name(ratio: float) -> str:
    return f"ratio_{ratio:.1f}"


@dataclass(frozen=True)
class Profile:
    """Evaluation settings and training settings: ``train`` holds the TrainConfig fields of every agent's own
    run (stage 2), ``pretrain_epochs`` the budget of the shared stage 1 (None: single stage)."""

    name: str
    speeds: tuple
    trials: int
    episodes: int
    horizon: int
    chirp_episodes: int
    chirp_duration: float
    train: dict
    pretrain_epochs: int | None = None


PROFILES = {
    # Paper budget (4000 x 5000 steps) and hyper-parameters (the original's lr_beta 1e-5 included), with the
    # speed settings of configs/optimal_fast.json: `fast` physics (same policy metrics as `faithful` within
    # their spread: `python -m speedpaper.bench profiles`), 20 batched environments, Fisher products on every
    # 5th state; one learning deviation: initial policy std 0.2 instead of 0.5 (README, "Deviations"; issue 5:
    # with 0.5 every agent leant on its joint limits and none walked).
    # Two stages (issue 5): 1310 epochs (6.55 M steps) of imitation at 1.25 m/s, then 1880 epochs (9.4 M steps)
    # of each agent's own run, the budgets of the shipped optimal (training/imitation_1.25, training/optimal):
    # 3190 epochs in all, below the paper's 4000.
    "paper": Profile("paper", layout.PAPER_SPEEDS, trials=5, episodes=3, horizon=1000, chirp_episodes=10,
                     chirp_duration=50.0,
                     train=dict(epochs=1880, physics="fast", num_envs=20, fvp_subsample=5, std0=0.2, eval_every=25,
                                checkpoint_every=10),
                     pretrain_epochs=1310),
    "smoke": Profile("smoke", (0.85, 1.25, 1.65), trials=2, episodes=1, horizon=150, chirp_episodes=2,
                     chirp_duration=3.0,
                     train=dict(epochs=2, steps_per_epoch=400, steps_per_fit=200, num_envs=4,
                                policy_hidden=(32, 32), critic_hidden=(32, 32), disc_hidden=(32, 16), z_dim=8,
                                disc_batch=200, checkpoint_every=2, cg_iters=10, torch_threads=1),
                     pretrain_epochs=2),
}


def get_profile(profile: str | None = None) -> Profile:
    profile = profile or os.environ.get("SPEEDPAPER_PROFILE", "paper")
    if profile not in PROFILES:
        raise ValueError(f"profile={profile!r}: expected one of {sorted(PROFILES)}")
    return PROFILES[profile]


def run_dir_of(name: str, profile: str = "paper") -> Path:
    """Where the profile's run of ``name`` lives: ``runs/paper/<name>`` or ``build/smoke-agents/<name>``."""
    return ROOT / ("runs/paper" if get_profile(profile).name == "paper" else "build/smoke-agents") / name


def agent_config(name: str, profile: str = "paper", **overrides) -> TrainConfig:
    """The TrainConfig of ``name``'s run in ``profile``. For a two-stage profile, stage 2 of any agent but
    :data:`PRETRAIN` warm-starts from the profile's pre-training checkpoint (a path relative to the project)."""
    prof = get_profile(profile)
    fields = {**prof.train, **agent_overrides(name)}
    if name == PRETRAIN:
        fields["epochs"] = prof.pretrain_epochs or fields.get("epochs", TrainConfig.epochs)
    elif prof.pretrain_epochs:
        fields["init_from"] = pretrain_checkpoint(prof.name)
    return TrainConfig(name=name, **{**fields, **overrides})


def pretrain_checkpoint(profile: str = "paper") -> str:
    """The shared stage-1 checkpoint of ``profile``, relative to the project root (as configs store it)."""
    return (run_dir_of(PRETRAIN, profile) / "checkpoint.pt").relative_to(ROOT).as_posix()


def needs_pretrain(cfg: TrainConfig, profile: str = "paper") -> bool:
    """Whether ``cfg`` warm-starts from the profile's shared pre-training run."""
    return (bool(get_profile(profile).pretrain_epochs) and cfg.name != PRETRAIN
            and cfg.init_from == pretrain_checkpoint(profile))


def _checkpoint_epoch(cfg: TrainConfig, run_dir: Path, profile: str) -> int | None:
    """Epoch of the run in ``run_dir`` if it was made with ``cfg`` (0: no checkpoint yet; None: a smoke run
    with another configuration). A paper-profile run with another configuration raises CheckpointError:
    a long run is never discarded silently."""
    from .checkpoint import CheckpointError, load_checkpoint

    ckpt = run_dir / "checkpoint.pt"
    if not ckpt.exists():
        return 0
    try:
        state = load_checkpoint(ckpt, expected_config=cfg.to_json(), defaults=TrainConfig().to_json())
    except CheckpointError:
        if get_profile(profile).name == "paper":
            raise
        return None
    return int(state["epoch"])


def _run_status(name: str, profile: str, overrides: dict | None = None):
    """``(cfg, run_dir, epoch, finished)`` of the profile's run of ``name``, read only: ``epoch`` as
    :func:`_checkpoint_epoch`, ``finished`` when all ``cfg.epochs`` are done and the policy is exported."""
    cfg = agent_config(name, profile, **(overrides or {}))
    run_dir = run_dir_of(name, profile)
    epoch = _checkpoint_epoch(cfg, run_dir, profile)
    return cfg, run_dir, epoch, bool(epoch) and epoch >= cfg.epochs and (run_dir / "policy.pt").exists()


def _open_agent_run(name: str, profile: str, overrides: dict):
    """``(cfg, run_dir, state)``; ``state`` is "done", "resume" or "new" (a run dir holding a stale smoke run
    or a run killed before its first checkpoint is removed)."""
    import shutil

    cfg, run_dir, epoch, finished = _run_status(name, profile, overrides)
    if epoch:
        return cfg, run_dir, "done" if finished else "resume"
    if run_dir.exists():
        shutil.rmtree(run_dir)
    return cfg, run_dir, "new"


def get_agent(name: str, profile: str = "paper", retrain: bool = False, progress: bool = True,
              on_epoch=None, bar_position: int | None = None, **overrides):
    """A trained agent (``speedpaper.pretrained.PretrainedAgent``) for the named configuration: shipped (paper
    profile, no ``retrain``, no overrides), else the profile's finished run, else trained or resumed now, after
    the shared pre-training run when the configuration warm-starts from it."""
    from . import pretrained
    from .train import open_run

    prof = get_profile(profile)
    if prof.name == "paper" and not retrain and not overrides and name in pretrained.available():
        return pretrained.load(name)
    cfg, run_dir, state = _open_agent_run(name, prof.name, overrides)
    if state == "done":
        return pretrained.load_file(run_dir / "policy.pt", name)
    if state == "new" and needs_pretrain(cfg, prof.name):
        get_agent(PRETRAIN, prof.name, retrain=True, progress=progress, on_epoch=on_epoch,
                  bar_position=bar_position)
    trainer = open_run(cfg, run_dir, resume=state == "resume")
    trainer.run(progress=progress, on_epoch=on_epoch, bar_position=bar_position)
    return pretrained.load_file(run_dir / "policy.pt", name)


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


def training_plan(names, profile: str = "paper") -> list:
    """``[(run name, epochs still to train)]`` for the agents ``names`` (one run per :func:`canonical_agent`),
    in training order: the shared pre-training first when a stage-2 run still has to start from it. Finished
    runs are left out; a paper-profile run with another configuration raises CheckpointError now, not hours
    into training."""
    def left(name):   # (config, epochs done, epochs still to train)
        cfg, _, epoch, finished = _run_status(name, profile)
        return cfg, epoch or 0, 0 if finished else cfg.epochs - (epoch or 0)

    plan, pretrain_needed = [], False
    for name in dict.fromkeys(canonical_agent(n) for n in names):
        cfg, done, todo = left(name)
        if todo:
            plan.append((name, todo))
            pretrain_needed |= done == 0 and needs_pretrain(cfg, profile)
    todo = left(PRETRAIN)[2] if pretrain_needed else 0
    return [(PRETRAIN, todo)] + plan if todo else plan


def training_hours_estimate(name: str, profile: str = "paper") -> float:
    """Rough lower bound of the time to train ``name`` from what exists now, on 2 CPU cores, in hours
    (the shared pre-training included when it has still to run)."""
    from .checkpoint import CheckpointError

    try:
        epochs = sum(e for _, e in training_plan([name], profile))
    except CheckpointError:  # a run with another configuration is in the way: count from scratch
        prof = get_profile(profile)
        epochs = agent_config(canonical_agent(name), profile).epochs + (prof.pretrain_epochs or 0)
    return epochs * SECONDS_PER_EPOCH / 3600.0


#: The agents `make paper` needs: the notebooks' default parameters (tests/test_results.py checks this).
PAPER_AGENTS = ("optimal", "random", "baseline", "ratio_0.0", "ratio_0.1", "ratio_0.2", "ratio_0.3", "ratio_0.4",
                "ratio_0.8")


def train_agents(names=PAPER_AGENTS, profile: str = "paper", progress: bool = True, out=print) -> list:
    """Train (or resume) every run :func:`training_plan` lists, one after another, with one progress bar per
    run and an overall bar whose ETA covers them all; returns the plan it trained."""
    from tqdm.auto import tqdm

    plan = training_plan(names, profile)
    total = sum(e for _, e in plan)
    if not plan:
        out(f"[train] every agent of {list(names)} is trained ({profile} profile)")
        return plan
    out(f"[train] {len(plan)} runs, {total} epochs to go ({', '.join(f'{n} {e}' for n, e in plan)}); "
        f">= {total * SECONDS_PER_EPOCH / 3600:.1f} h on 2 CPU cores")
    with tqdm(total=total, desc="all agents", unit="epoch", disable=not progress, position=0,
              dynamic_ncols=True) as overall:
        for name, _ in plan:
            get_agent(name, profile, retrain=True, progress=progress, on_epoch=lambda row: overall.update(1),
                      bar_position=1 if progress else None)
    return plan


def _finished_paper_run(name: str):
    """The exported policy of a finished ``runs/paper/<name>`` run (same config, all epochs), else None."""
    from . import pretrained
    from .checkpoint import CheckpointError

    try:
        _, run_dir, _, finished = _run_status(name, "paper")
    except CheckpointError:
        return None
    return pretrained.load_file(run_dir / "policy.pt", name) if finished else None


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
