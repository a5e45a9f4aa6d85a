"""Trained agents shipped with the package, loaded by name: ``speedpaper.pretrained.load("optimal")``.

Each agent is ``<name>.pt`` in this folder: the policy's state dict (mean network, log-std and its
observation standardizer) with the run config, epoch and env-step count, written by
:func:`speedpaper.train.export_policy`, loaded with ``torch.load(weights_only=True)``.
``<name>.json`` beside it records how it was trained (budget, wall time, git revision, and in ``run_meta``
the run's meta.json with its warm start, if any).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from .. import layout
from ..agents import GaussianPolicy, Standardizer
from ..checkpoint import CheckpointError, load_checkpoint

HERE = Path(__file__).resolve().parent


@dataclass
class PretrainedAgent:
    name: str
    policy: GaussianPolicy
    config: dict
    epoch: int
    env_steps: int                  # env steps of this run
    warm_start_env_steps: int = 0   # env steps of the run it warm-started from (stage 1 of two stages)

    @property
    def total_env_steps(self) -> int:
        """Env steps behind this policy, the warm-start run's included."""
        return self.env_steps + self.warm_start_env_steps


def available() -> list[str]:
    return sorted(p.stem for p in HERE.glob("*.pt"))


def policy_from_export(state: dict) -> GaussianPolicy:
    cfg = state["config"]
    policy = GaussianPolicy(layout.OBS_DIM, layout.ACTION_DIM, tuple(cfg["policy_hidden"]), cfg["std0"],
                            standardizer=Standardizer(layout.OBS_DIM))
    policy.load_state_dict(state["policy"])
    policy.eval()
    return policy


def run_meta_of(path) -> dict:
    """The training run's meta.json for an export at ``path``: ``meta.json`` beside a run's ``policy.pt``, or
    the ``run_meta`` that a shipped ``<name>.json`` holds; {} when neither is there."""
    path = Path(path)
    for candidate, key in ((path.parent / "meta.json", None), (path.with_suffix(".json"), "run_meta")):
        if candidate.is_file():
            try:
                d = json.loads(candidate.read_text())
                if key:
                    d = d.get(key) if isinstance(d, dict) else None
                    d = json.loads(d) if isinstance(d, str) else d   # ship_agent stores meta.json as text
            except json.JSONDecodeError as exc:
                raise CheckpointError(f"{candidate}: unreadable run metadata ({exc})") from exc
            if isinstance(d, dict):
                return d
    return {}


def load_file(path, name: str | None = None) -> PretrainedAgent:
    state = load_checkpoint(path)
    if "policy" not in state or "config" not in state:
        raise CheckpointError(f"{path}: not an exported policy (expected keys 'policy' and 'config')")
    warm = run_meta_of(path).get("warm_start") if state["config"].get("init_from") else None
    return PretrainedAgent(name or Path(path).stem, policy_from_export(state), state["config"],
                           int(state.get("epoch", 0)), int(state.get("env_steps", 0)),
                           int(warm.get("env_steps", 0)) if isinstance(warm, dict) else 0)


def load(name: str) -> PretrainedAgent:
    """The shipped agent ``name`` (see :func:`available`)."""
    path = HERE / f"{name}.pt"
    if not path.exists():
        raise KeyError(f"no pretrained agent {name!r}; available: {available()}")
    return load_file(path, name)
