"""The computations behind notebooks 02-05 (paper Results B-D, Table I, Figs. 3-6).

Agents
    :func:`load_agents` wraps :func:`speedpaper.results.available_agent`: in the ``paper`` profile an agent
    that is neither shipped nor already trained is reported (a notice) and comes back as None instead of being
    trained for hours inside ``make paper``; in ``smoke`` every agent is trained tiny.

Evaluation (paper Methods D) with a cache
    :func:`evaluate_agent` runs :func:`speedpaper.evaluate.evaluate_policy` with the profile's settings against
    :func:`speedpaper.synth.ground_truth_cycles`, in the agent's own training physics, speed measure and reset
    reference (the training run's reference motion, not the environment's built-in fixture). Results are
    cached in ``build/evaluations/<profile>/<name>.json`` (plus readable ``<name>.csv`` per speed and
    ``<name>_per_trial.csv``), keyed by a SHA-256 of: the policy weights and training config, the evaluation
    settings, the ground truth, the reset reference and the source of the simulation/evaluation code. Any
    change re-evaluates; an unchanged agent is read back bit-for-bit. Chirp tests and kinetics are cached the
    same way (``<name>_chirp.json``, ``<name>_kinetics.json``).

Comparisons
    :func:`curriculum_comparison` (Fig. 3), :func:`reward_table` (Table I, with the paper's exclusion rule),
    :func:`baseline_vs_optimal` (Fig. 5 A-C), :func:`chirp_tracking` (Fig. 5 D), :func:`kinetics_cycles` and
    :func:`dataset_kinetics` (Fig. 6), :func:`gait_snapshots` (Fig. 4).

Paired statistics pair trial *i* of one agent with trial *i* of the other: :func:`evaluate_policy` seeds trial
*i* with ``seed + 1000 i`` for every agent, so both see the same initial states.
"""
from __future__ import annotations

import datetime as _dt
import functools
import hashlib
import json
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd

from . import layout, metrics, results, stats
from .model import get_profile as physics_profile
from .evaluate import EVAL_JOINTS, N_POINTS, Evaluation, evaluate_policy, joint_angles_deg, run_episodes

ROOT = Path(__file__).resolve().parent.parent
CACHE_VERSION = 1
#: Source files whose change invalidates cached evaluations (simulation, task, evaluation, metrics).
CODE_FILES = ("evaluate.py", "metrics.py", "task.py", "env.py", "vec_env.py", "model.py",
              "assets/humanoid_torque.xml", "experiments.py")

JOINT_LABELS = {"hip_flexion": "Hip", "knee_angle": "Knee", "ankle_angle": "Ankle"}
CRITERIA = (("speed_rmse", "Speed RMSE (m/s)", "min"), ("speed_r2", "Speed R²", "max"),
            ("joint_rmse", "Joint-angle RMSE (deg)", "min"), ("joint_r2", "Joint-angle R²", "max"))

# -- the paper's numbers -------------------------------------------------------------------------------------
#: Results B: progressive vs random curriculum, percent change (mean, SD) over trials.
PAPER_CURRICULUM = {"joint_rmse": (-41.48, 3.06), "joint_r2": (47.77, 4.37), "speed_rmse": (-35.11, 16.46),
                    "speed_r2": (5.67, 2.31)}
#: Table I: λ -> {criterion: (mean, SD) or None ("-": excluded)}.
PAPER_TABLE1 = {
    0.0: {"speed_rmse": (0.51, 0.02), "speed_r2": (-0.85, 0.14), "joint_rmse": (5.42, 0.16), "joint_r2": (0.80, 0.01)},
    0.1: {"speed_rmse": (0.19, 0.01), "speed_r2": (0.73, 0.02), "joint_rmse": (3.86, 0.07), "joint_r2": (0.90, 0.01)},
    0.2: {"speed_rmse": (0.13, 0.01), "speed_r2": (0.88, 0.01), "joint_rmse": (4.97, 0.06), "joint_r2": (0.85, 0.01)},
    0.3: {"speed_rmse": (0.08, 0.02), "speed_r2": (0.95, 0.02), "joint_rmse": (5.38, 0.15), "joint_r2": (0.81, 0.01)},
    0.4: {"speed_rmse": (0.07, 0.01), "speed_r2": (0.96, 0.01), "joint_rmse": None, "joint_r2": None},
    0.5: {"speed_rmse": (0.06, 0.01), "speed_r2": (0.98, 0.01), "joint_rmse": (5.24, 0.08), "joint_r2": (0.83, 0.01)},
}
#: Results D: optimal vs baseline, (mean, SD) over trials.
PAPER_OPTIMAL_BASELINE = {
    "optimal": {"speed_rmse": (0.06, 0.01), "joint_rmse": (5.24, 0.09), "speed_r2": (0.98, 0.01),
                "joint_r2": (0.83, 0.01)},
    "baseline": {"speed_rmse": (0.24, 0.01), "joint_rmse": (6.49, 0.12), "speed_r2": (0.59, 0.01),
                 "joint_r2": (0.70, 0.02)},
}
#: Fig. 5 D: chirp target (Methods D).
CHIRP = dict(v_min=layout.SPEED_MIN, v_max=layout.SPEED_MAX, f0=0.01, f1=0.05)

#: Sign that maps Fukuchi's sagittal joint moments (``{L,R}{Hip,Knee,Ankle}MomentZ``, N m/kg) to the reported
#: convention (extensor / plantarflexor positive). Found from the shipped files (all 64 trials of subjects
#: 12-15, 38, 40-42): the hip moment is negative in early stance (2-12 %) and positive in late stance
#: (40-55 %), i.e. flexor-positive -> negated; the ankle moment peaks at +0.9-1.9 N m/kg near 50 %
#: (plantarflexor-positive) and the knee is positive in loading response and negative in late swing
#: (extensor-positive) -> kept.
FUKUCHI_MOMENT_SIGN = {"hip_flexion": -1.0, "knee_angle": 1.0, "ankle_angle": 1.0}
FUKUCHI_MOMENT_COLUMN = {"hip_flexion": "HipMomentZ", "knee_angle": "KneeMomentZ", "ankle_angle": "AnkleMomentZ"}
QUANTITIES = ("angle", "moment", "power")
QUANTITY_UNITS = {"angle": "deg", "moment": "N m/kg", "power": "W/kg"}


# ==========================================================================================================
# hashing and the cache
# ==========================================================================================================
def _sha_json(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def _sha_arrays(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def agent_sha(agent) -> str:
    """SHA-256 of an agent's policy weights (incl. its observation standardizer) and training config.

    The same weights give the same hash whichever file they were loaded from (shipped ``.pt``, a run's
    ``policy.pt``); any retraining changes it."""
    h = hashlib.sha256()
    sd = agent.policy.state_dict()
    for k in sorted(sd):
        t = sd[k].detach().cpu().contiguous()
        h.update(k.encode())
        h.update(str(tuple(t.shape)).encode())
        h.update(str(t.dtype).encode())
        h.update(t.numpy().tobytes())
    h.update(json.dumps(agent.config, sort_keys=True, default=str).encode())
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def code_sha() -> str:
    h = hashlib.sha256()
    base = Path(__file__).resolve().parent
    for rel in CODE_FILES:
        p = base / rel
        h.update(rel.encode())
        h.update(p.read_bytes() if p.exists() else b"")
    return h.hexdigest()


def cache_root(cache_dir=None) -> Path:
    """``cache_dir``, else ``$SPEEDPAPER_EVAL_CACHE``, else ``build/evaluations`` in the repository."""
    if cache_dir is not None:
        return Path(cache_dir)
    return Path(os.environ.get("SPEEDPAPER_EVAL_CACHE", ROOT / "build" / "evaluations"))


def _cache_file(cache_dir, profile: str, name: str, kind: str) -> Path:
    stem = name if kind == "eval" else f"{name}_{kind}"
    return cache_root(cache_dir) / profile / f"{stem}.json"


def _write_json(path: Path, obj) -> None:
    from .checkpoint import atomic_write

    atomic_write(path, lambda tmp: Path(tmp).write_text(json.dumps(obj, allow_nan=True)))


def cached(kind: str, name: str, profile: str, key: dict, compute, dump, load, cache_dir=None,
           refresh: bool = False):
    """``compute()`` once per ``key``: stored with ``dump(result)`` (JSON-able), returned with ``load``."""
    path = _cache_file(cache_dir, profile, name, kind)
    sha = _sha_json(key)
    if not refresh and path.exists():
        try:
            d = json.loads(path.read_text())
            if d.get("key_sha") == sha:
                return load(d["payload"])
        except (OSError, ValueError, KeyError, TypeError):
            pass  # unreadable or stale: recompute
    result = compute()
    _write_json(path, {"key_sha": sha, "key": key, "kind": kind, "name": name, "profile": profile,
                       "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                       "payload": dump(result)})
    return result


def df_to_json(df: pd.DataFrame) -> dict:
    """Column-wise, exact (floats round-trip through JSON's repr)."""
    return {"columns": [str(c) for c in df.columns], "dtypes": [str(t) for t in df.dtypes],
            "values": [df[c].tolist() for c in df.columns]}


def df_from_json(d: dict) -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(v, dtype=t) for c, t, v in zip(d["columns"], d["dtypes"], d["values"])},
                        columns=d["columns"])


def _evaluation_dump(ev: Evaluation) -> dict:
    cycles = [{"trial": int(t), "speed": float(v), "cycles": {j: np.asarray(c).tolist() for j, c in cyc.items()}}
              for (t, v), cyc in ev.mean_cycles.items()]
    return {"per_speed": df_to_json(ev.per_speed), "per_trial": df_to_json(ev.per_trial), "mean_cycles": cycles}


def _evaluation_load(d: dict) -> Evaluation:
    cycles = {(int(c["trial"]), float(c["speed"])): {j: np.asarray(v, dtype=np.float64) for j, v in c["cycles"].items()}
              for c in d["mean_cycles"]}
    return Evaluation(df_from_json(d["per_speed"]), df_from_json(d["per_trial"]), cycles)


# ==========================================================================================================
# agents, their simulation context and ground truth
# ==========================================================================================================
def load_agents(names, profile: str = "paper", retrain: bool = False, notice=print, progress: bool = False) -> dict:
    """``{name: agent or None}`` via :func:`speedpaper.results.available_agent` (None: not shipped/trained)."""
    return {n: results.available_agent(n, profile, retrain=retrain, progress=progress, notice=notice)
            for n in dict.fromkeys(names)}


@functools.lru_cache(maxsize=4)
def _reference(path: str | None):
    from .train import default_reference

    return default_reference(SimpleNamespace(reference=path))


def agent_context(agent) -> dict:
    """How ``agent`` was trained: physics, speed measure, reset reference (a ReferenceMotion or None)."""
    cfg = agent.config
    return {"physics": cfg.get("physics", "faithful"), "speed_measure": cfg.get("speed_measure", "pelvis"),
            "reference": _reference(cfg.get("reference"))}


def _reference_sha(ref) -> str | None:
    return None if ref is None else _sha_arrays(ref.qpos, ref.qvel)


@functools.lru_cache(maxsize=8)
def _ground_truth(speeds: tuple, expert_data: str | None) -> dict:
    from .synth import ExpertData, ground_truth_cycles

    expert = ExpertData.load(expert_data) if expert_data else None
    return ground_truth_cycles(speeds, expert=expert)


def ground_truth(speeds, expert_data: str | None = None) -> dict:
    """:func:`speedpaper.synth.ground_truth_cycles` (``{speed: {joint: (101,) deg}}``), memoised."""
    return _ground_truth(tuple(round(float(v), 2) for v in speeds), expert_data)


def eval_settings(profile: str = "paper", **overrides) -> dict:
    """The profile's evaluation protocol: speeds, trials, episodes, horizon, seed, min_stride, side."""
    p = results.get_profile(profile)
    s = {"speeds": [round(float(v), 2) for v in p.speeds], "trials": p.trials, "episodes": p.episodes,
         "horizon": p.horizon, "seed": 0, "min_stride": 60, "side": "l"}
    unknown = sorted(set(overrides) - set(s))
    if unknown:
        raise ValueError(f"eval_settings: unknown settings {unknown}; expected some of {sorted(s)}")
    s.update(overrides)
    s["speeds"] = [round(float(v), 2) for v in s["speeds"]]
    return s


def _base_key(agent, ctx: dict) -> dict:
    return {"version": CACHE_VERSION, "agent_sha": agent_sha(agent), "code_sha": code_sha(),
            "physics": ctx["physics"], "speed_measure": ctx["speed_measure"],
            "reference_sha": _reference_sha(ctx["reference"])}


# ==========================================================================================================
# evaluation (paper protocol)
# ==========================================================================================================
def evaluate_agent(agent, profile: str = "paper", name: str | None = None, cache_dir=None, refresh: bool = False,
                   **overrides) -> Evaluation:
    """The paper's evaluation of ``agent`` at the profile's settings (``overrides``: see :func:`eval_settings`),
    cached (see the module docstring)."""
    prof = results.get_profile(profile)
    name = name or agent.name
    settings = eval_settings(prof.name, **overrides)
    ctx = agent_context(agent)
    gt = ground_truth(settings["speeds"], agent.config.get("expert_data"))
    key = {**_base_key(agent, ctx), "kind": "eval", "settings": settings,
           "ground_truth_sha": _sha_arrays(*[gt[v][j] for v in sorted(gt) for j in EVAL_JOINTS])}

    def compute():
        return evaluate_policy(agent.policy, gt, speeds=settings["speeds"], trials=settings["trials"],
                               episodes=settings["episodes"], horizon=settings["horizon"], physics=ctx["physics"],
                               reference=ctx["reference"], seed=settings["seed"], min_stride=settings["min_stride"],
                               side=settings["side"], speed_measure=ctx["speed_measure"])

    ev = cached("eval", name, prof.name, key, compute, _evaluation_dump, _evaluation_load, cache_dir, refresh)
    base = _cache_file(cache_dir, prof.name, name, "eval")
    from .checkpoint import atomic_write

    atomic_write(base.with_suffix(".csv"), lambda tmp: ev.per_speed.to_csv(tmp, index=False))
    atomic_write(base.with_name(f"{name}_per_trial.csv"), lambda tmp: ev.per_trial.to_csv(tmp, index=False))
    return ev


def evaluate_agents(agents, profile: str = "paper", retrain: bool = False, cache_dir=None, refresh: bool = False,
                    notice=print, **overrides) -> dict:
    """``{name: Evaluation or None}``. ``agents``: names (loaded with :func:`load_agents`) or ``{name: agent}``;
    a None agent (not shipped) gives None."""
    if not isinstance(agents, dict):
        agents = load_agents(agents, profile, retrain=retrain, notice=notice)
    return {n: (None if a is None else evaluate_agent(a, profile, n, cache_dir, refresh, **overrides))
            for n, a in agents.items()}


def gait_shape(evaluations: dict, expert_data: str | None = None) -> pd.DataFrame:
    """Per agent and target speed: stride time (s) and range of motion (deg) of the mean left-leg cycle,
    beside the synthetic expert data's (:func:`speedpaper.evaluate.gait_shape_table`); None evaluations skipped.
    Columns: agent, target_speed, stride_time_s (kept strides), stride_time_all_s (every stride), kept_fraction,
    joint_rmse, joint_rmse_all (deg), rom_<joint>, truth_rom_<joint>, truth_stride_time_s."""
    from .evaluate import gait_shape_table
    from .synth import ExpertData, default_expert_data, expert_stride_times

    expert = ExpertData.load(expert_data) if expert_data else default_expert_data()
    stride_s = expert_stride_times(expert)
    frames = []
    for name, ev in evaluations.items():
        if ev is None:
            continue
        speeds = sorted(ev.per_speed["target_speed"].unique())
        table = gait_shape_table(ev, ground_truth(speeds, expert_data), stride_s).reset_index()
        frames.append(table.assign(agent=name))
    if not frames:
        return pd.DataFrame()
    out = pd.concat(frames, ignore_index=True)
    return out[["agent"] + [c for c in out.columns if c != "agent"]]


def per_trial_joint_rmse(ev: Evaluation) -> pd.DataFrame:
    """Per trial (rows) and joint (columns ``hip_flexion`` ...): RMSE (deg) averaged over the speeds with a valid
    stride (NaN where a trial has none)."""
    cols = [f"rmse_{j}" for j in EVAL_JOINTS]
    ps = ev.per_speed.copy()
    for c in cols:
        if c not in ps:
            ps[c] = np.nan
    out = ps.groupby("trial")[cols].mean()
    out.columns = list(EVAL_JOINTS)
    return out.reindex(ev.per_trial["trial"].to_numpy())


def n_valid_strides(ev: Evaluation) -> int:
    """Gait cycles (strides >= ``min_stride`` steps) over all trials and speeds."""
    return int(ev.per_speed["n_cycles"].sum())


def _paired(a: pd.Series, b: pd.Series) -> tuple[np.ndarray, np.ndarray]:
    """Values of the trials present and finite in both (paired by trial index)."""
    df = pd.concat([a.rename("a"), b.rename("b")], axis=1).dropna()
    return df["a"].to_numpy(dtype=float), df["b"].to_numpy(dtype=float)


def _trial_series(ev: Evaluation, metric: str) -> pd.Series:
    if metric in ev.per_trial:
        return ev.per_trial.set_index("trial")[metric].astype(float)
    j = metric.removeprefix("rmse_")
    return per_trial_joint_rmse(ev)[j].astype(float)


def compare_metric(new: Evaluation | None, old: Evaluation | None, metric: str) -> dict:
    """Mean ± SD of ``metric`` for both, the per-trial percent change new vs old
    (:func:`speedpaper.stats.percent_change`) and a paired t-test of new vs old, over the trials where both
    have a finite value (NaN where fewer than 2)."""
    out = {"metric": metric}
    for tag, ev in (("a", new), ("b", old)):
        vals = _trial_series(ev, metric).dropna().to_numpy() if ev is not None else np.array([])
        m, s = stats.mean_sd(vals) if len(vals) else (np.nan, np.nan)
        out.update({f"{tag}_mean": m, f"{tag}_sd": s, f"{tag}_n": len(vals)})
    nan = dict(change_mean=np.nan, change_sd=np.nan, n_pairs=0, t=np.nan, p=np.nan, significant=False)
    if new is None or old is None:
        return {**out, **nan}
    x, y = _paired(_trial_series(new, metric), _trial_series(old, metric))
    res = {**nan, "n_pairs": len(x)}
    if len(x) >= 1 and np.all(y != 0):
        pc = stats.percent_change(x, y)
        res.update(change_mean=pc.mean, change_sd=pc.sd)
    if len(x) >= 2:
        tt = stats.paired_ttest(x, y)
        res.update(t=tt.t, p=tt.p, significant=tt.significant)
    return {**out, **res}


def stars(p: float, alpha: float = 0.05) -> str:
    """``"*"`` where p < alpha (the paper marks significance with one asterisk), else ``""``."""
    return "*" if np.isfinite(p) and p < alpha else ""


# ==========================================================================================================
# Fig. 3: progressive vs random curriculum
# ==========================================================================================================
def curriculum_comparison(progressive: Evaluation | None, random: Evaluation | None) -> pd.DataFrame:
    """One row per criterion: progressive and random mean ± SD over trials, percent change progressive vs random
    (negative = lower with progressive) mean ± SD over paired trials, paired t-test, and the paper's change."""
    rows = []
    for metric, label, _ in CRITERIA:
        r = compare_metric(progressive, random, metric)
        pm, ps = PAPER_CURRICULUM[metric]
        rows.append({"metric": metric, "label": label, "progressive_mean": r["a_mean"], "progressive_sd": r["a_sd"],
                     "random_mean": r["b_mean"], "random_sd": r["b_sd"], "progressive_trials": r["a_n"],
                     "random_trials": r["b_n"], "n_pairs": r["n_pairs"],
                     "change_pct_mean": r["change_mean"], "change_pct_sd": r["change_sd"], "t": r["t"], "p": r["p"],
                     "significant": r["significant"], "paper_change_pct_mean": pm, "paper_change_pct_sd": ps})
    order = ["joint_rmse", "joint_r2", "speed_rmse", "speed_r2"]
    return pd.DataFrame(rows).set_index("metric").loc[order].reset_index()


def per_speed_summary(ev: Evaluation,
                      columns=("measured_speed", "joint_rmse", "joint_r2", "fall_rate")) -> pd.DataFrame:
    """Per target speed: mean and SD over trials of the per-speed columns (NaN-aware) and trials with strides."""
    ps = ev.per_speed.copy()
    for c in columns:
        if c not in ps:
            ps[c] = np.nan
    g = ps.groupby("target_speed")
    out = pd.concat([g[list(columns)].mean().add_suffix("_mean"), g[list(columns)].std(ddof=1).add_suffix("_sd")],
                    axis=1)
    out["trials_with_strides"] = g["n_cycles"].apply(lambda s: int((s > 0).sum()))
    out["trials"] = g.size()
    return out.reset_index()


# ==========================================================================================================
# Table I: reward ratios
# ==========================================================================================================
@dataclass
class RewardTable:
    """``values``: numbers, status and best flags per λ; ``display``: Table I as text ("mean ± SD", "–",
    best in bold with ``**``); ``latex``: the same as a LaTeX tabular."""

    values: pd.DataFrame
    display: pd.DataFrame
    latex: str


def reward_table(evaluations: dict, digits: dict | None = None, budgets: dict | None = None) -> RewardTable:
    """Table I from ``{λ: Evaluation or None}`` (None: agent not trained).

    ``budgets``: ``{λ: env steps the agent was trained for}``, shown as a "Training (M steps)" column so that rows
    trained for less than the paper's 20 M steps say so.

    The paper's rule: a configuration whose episodes hold **no valid stride** (no gait cycle of >= 60 steps, at
    any speed or trial) has no joint-angle metrics: its joint columns show "–" and it is *excluded*; its speed
    metrics are still shown (as the paper's λ = 0.4 row). The best value per criterion (lowest RMSE, highest
    R²) is marked among the included configurations only. Joint metrics are the mean ± SD over the trials that
    have a stride (``trials_with_strides`` says how many).
    """
    digits = digits or {"speed_rmse": 2, "speed_r2": 2, "joint_rmse": 2, "joint_r2": 2}
    rows = []
    for lam in sorted(evaluations, key=float):
        ev = evaluations[lam]
        lam_f = round(float(lam), 1)
        r = {"speed_ratio": lam_f, "disc_ratio": round(1.0 - lam_f, 1)}
        budget = (budgets or {}).get(lam)
        r["env_steps"] = int(budget) if budget is not None and ev is not None else np.nan
        if ev is None:
            r.update(status="not trained", trials=0, trials_with_strides=0, n_strides=0)
            for m, _, _ in CRITERIA:
                r[f"{m}_mean"] = r[f"{m}_sd"] = np.nan
        else:
            pt = ev.per_trial
            n_str = n_valid_strides(ev)
            with_str = ev.per_speed.groupby("trial")["n_cycles"].sum() > 0
            r.update(status="ok" if n_str > 0 else "excluded: no valid stride", trials=len(pt),
                     trials_with_strides=int(with_str.sum()), n_strides=n_str)
            for m, _, _ in CRITERIA:
                vals = pt[m].astype(float).dropna().to_numpy() if m in pt else np.array([])
                if m.startswith("joint") and n_str == 0:
                    vals = np.array([])
                r[f"{m}_mean"], r[f"{m}_sd"] = stats.mean_sd(vals) if len(vals) else (np.nan, np.nan)
        paper = PAPER_TABLE1.get(lam_f, {})
        for m, _, _ in CRITERIA:
            pv = paper.get(m, "absent") if paper else "absent"
            r[f"paper_{m}"] = ("–" if pv is None else "" if pv == "absent"
                               else stats.format_mean_sd(pv[0], pv[1], digits=2))
        rows.append(r)
    values = pd.DataFrame(rows)
    ok = values["status"] == "ok"
    for m, _, sense in CRITERIA:
        col = values[f"{m}_mean"].where(ok)
        best = col.min() if sense == "min" else col.max()
        values[f"best_{m}"] = ok & np.isfinite(col) & np.isclose(col, best, rtol=0, atol=1e-12)

    def cell(r, m, bold_md=True):
        if r["status"] == "not trained":
            return "not trained"
        mean, sd = r[f"{m}_mean"], r[f"{m}_sd"]
        if not np.isfinite(mean):
            return "–"
        sd_ok = np.isfinite(sd)
        txt = stats.format_mean_sd(mean, sd if sd_ok else 0.0, digits=digits[m])
        if not sd_ok:
            txt = txt.split(" ±")[0]
        return f"**{txt}**" if (bold_md and r[f"best_{m}"]) else txt

    disp = pd.DataFrame({
        "Discriminator": [f"{v:g}" for v in values["disc_ratio"]],
        "Speed": [f"{v:g}" for v in values["speed_ratio"]],
        **{label: [cell(r, m) for _, r in values.iterrows()] for m, label, _ in CRITERIA},
        "Status": values["status"].tolist(),
    })
    if budgets is not None:
        disp.insert(len(disp.columns) - 1, "Training (M steps)",
                    [f"{v / 1e6:.3g}" if np.isfinite(v) else "" for v in values["env_steps"].astype(float)])
    lines = [r"\begin{tabular}{|c|c|c|c|c|c|}", r"\hline",
             r"\multicolumn{2}{|c|}{Reward ratio} & \multicolumn{2}{c|}{Target vs.\ measured speed} & "
             r"\multicolumn{2}{c|}{Ground truth vs.\ measured joint angle} \\", r"\hline",
             r"Discriminator & Speed & RMSE (m/s) & $R^2$ & RMSE ($^\circ$) & $R^2$ \\", r"\hline"]
    for _, r in values.iterrows():
        cells = []
        for m, _, _ in CRITERIA:
            c = cell(r, m, bold_md=False)
            c = "--" if c == "–" else c.replace(" ± ", r"$\pm$")
            if r[f"best_{m}"]:
                c = rf"\textbf{{{c}}}"
            cells.append(c)
        lines.append(f"{r['disc_ratio']:g} & {r['speed_ratio']:g} & " + " & ".join(cells) + r" \\")
        lines.append(r"\hline")
    lines.append(r"\end{tabular}")
    return RewardTable(values, disp, "\n".join(lines) + "\n")


# ==========================================================================================================
# Fig. 5 A-C: optimal vs baseline
# ==========================================================================================================
@dataclass
class AgentComparison:
    """``per_speed``: measured speed per target (mean ± SD over trials) per agent; ``per_joint``: joint-angle
    RMSE per joint (mean ± SD over trials of the per-trial mean over speeds) per agent; ``tests``: paired
    t-tests (optimal vs baseline) per criterion with the paper's numbers."""

    per_speed: pd.DataFrame
    per_joint: pd.DataFrame
    tests: pd.DataFrame


def baseline_vs_optimal(optimal: Evaluation | None, baseline: Evaluation | None) -> AgentComparison:
    speed_rows, joint_rows = [], []
    for tag, ev in (("optimal", optimal), ("baseline", baseline)):
        if ev is None:
            continue
        s = per_speed_summary(ev)
        s.insert(0, "agent", tag)
        speed_rows.append(s)
        pj = per_trial_joint_rmse(ev)
        for j in EVAL_JOINTS:
            vals = pj[j].dropna().to_numpy()
            m, sd = stats.mean_sd(vals) if len(vals) else (np.nan, np.nan)
            joint_rows.append({"agent": tag, "joint": j, "rmse_mean": m, "rmse_sd": sd, "trials": len(vals)})
    tests = []
    for metric in ("speed_rmse", "speed_r2", "joint_rmse", "joint_r2") + tuple(f"rmse_{j}" for j in EVAL_JOINTS):
        r = compare_metric(optimal, baseline, metric)
        po = PAPER_OPTIMAL_BASELINE["optimal"].get(metric)
        pb = PAPER_OPTIMAL_BASELINE["baseline"].get(metric)
        tests.append({"metric": metric, "optimal_mean": r["a_mean"], "optimal_sd": r["a_sd"],
                      "baseline_mean": r["b_mean"], "baseline_sd": r["b_sd"], "n_pairs": r["n_pairs"],
                      "t": r["t"], "p": r["p"], "significant": r["significant"], "stars": stars(r["p"]),
                      "paper_optimal": stats.format_mean_sd(*po) if po else "",
                      "paper_baseline": stats.format_mean_sd(*pb) if pb else ""})
    return AgentComparison(pd.concat(speed_rows, ignore_index=True) if speed_rows else pd.DataFrame(),
                           pd.DataFrame(joint_rows), pd.DataFrame(tests))


# ==========================================================================================================
# Fig. 5 D: chirp speed tracking
# ==========================================================================================================
@dataclass
class ChirpResult:
    """Per-step arrays (T = duration / dt): ``time`` s, ``target`` m/s; (T, E) ``measured`` (raw per-step speed)
    and ``smoothed`` (centred moving average over ``smooth_s``), NaN after an episode ended; over episodes
    ``mean``/``sd`` (of ``smoothed``, NaN-aware) and ``n_alive``; per episode ``lengths``, ``fell``,
    ``rmse`` (smoothed vs target over its steps, m/s) and ``r2`` (NaN for an episode shorter than the window)."""

    time: np.ndarray
    target: np.ndarray
    measured: np.ndarray
    smoothed: np.ndarray
    mean: np.ndarray
    sd: np.ndarray
    n_alive: np.ndarray
    lengths: np.ndarray
    fell: np.ndarray
    rmse: np.ndarray
    r2: np.ndarray
    settings: dict = field(default_factory=dict)

    def summary(self) -> dict:
        rm, rs = stats.mean_sd(self.rmse[np.isfinite(self.rmse)]) if np.isfinite(self.rmse).any() else (np.nan,) * 2
        qm, qs = stats.mean_sd(self.r2[np.isfinite(self.r2)]) if np.isfinite(self.r2).any() else (np.nan,) * 2
        return {"episodes": len(self.lengths), "duration_s": self.settings.get("duration"),
                "completed": int((~self.fell & (self.lengths >= len(self.time))).sum()), "falls": int(self.fell.sum()),
                "mean_length_s": float(self.lengths.mean() * self.settings.get("dt", 0.01)),
                "rmse_mean": rm, "rmse_sd": rs, "r2_mean": qm, "r2_sd": qs}


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average of a (T,) series over ``window`` samples; at the ends (and for series shorter than
    the window) it averages the samples that exist."""
    s = pd.Series(np.asarray(x, dtype=float))
    return s.rolling(max(1, int(window)), center=True, min_periods=1).mean().to_numpy()


def chirp_tracking(policy, duration: float = 50.0, episodes: int = 10, v_min: float = CHIRP["v_min"],
                   v_max: float = CHIRP["v_max"], f0: float = CHIRP["f0"], f1: float = CHIRP["f1"],
                   smooth_s: float = 1.0, physics: str = "faithful", reference=None, speed_measure: str = "pelvis",
                   seed: int = 0, deterministic: bool = False) -> ChirpResult:
    """Dynamic speed tracking (paper Methods D, Fig. 5 D): ``episodes`` episodes of ``duration`` s whose
    commanded speed is :func:`speedpaper.metrics.chirp_speed` (frequency rising linearly f0 -> f1 over the
    duration, between v_min and v_max; starting at the mid speed). The per-step forward speed oscillates
    within each stride, so it is smoothed with a centred ``smooth_s`` moving average (1 s ≈ one stride)
    before it is compared with the target."""
    from .model import get_profile

    dt = get_profile(physics).control_dt
    horizon = int(round(duration / dt))
    n = int(episodes)

    def schedule(t):
        return np.full(n, float(metrics.chirp_speed(t, v_min, v_max, f0, f1, duration)))

    ro = run_episodes(policy, np.full(n, float(metrics.chirp_speed(0.0, v_min, v_max, f0, f1, duration))),
                      horizon=horizon, physics=physics, reference=reference, seed=seed, deterministic=deterministic,
                      speed_schedule=schedule, speed_measure=speed_measure)
    time = np.arange(horizon) * dt
    target = np.asarray(metrics.chirp_speed(time, v_min, v_max, f0, f1, duration), dtype=float)
    measured = np.full((horizon, n), np.nan)
    smoothed = np.full((horizon, n), np.nan)
    rmse, r2 = np.full(n, np.nan), np.full(n, np.nan)
    window = int(round(smooth_s / dt))
    for i in range(n):
        L = int(ro.lengths[i])
        measured[:L, i] = ro.speed[:L, i]
        smoothed[:L, i] = moving_average(ro.speed[:L, i], window)
        if L >= max(2, window):      # an episode shorter than the smoothing window gets no error
            rmse[i] = metrics.rmse(target[:L], smoothed[:L, i])
            if np.ptp(target[:L]) > 0:
                r2[i] = metrics.r_squared(target[:L], smoothed[:L, i])
    alive = np.isfinite(smoothed)
    n_alive = alive.sum(axis=1)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)      # all-NaN rows after every episode ended
        mean = np.nanmean(np.where(alive, smoothed, np.nan), axis=1)
        sd = np.where(n_alive >= 2, np.nanstd(smoothed, axis=1, ddof=1), np.nan)
    settings = dict(duration=duration, episodes=n, v_min=v_min, v_max=v_max, f0=f0, f1=f1, smooth_s=smooth_s,
                    physics=physics, speed_measure=speed_measure, seed=seed, dt=dt, horizon=horizon,
                    deterministic=deterministic)
    return ChirpResult(time, target, measured, smoothed, mean, sd, n_alive, ro.lengths.astype(int), ro.fell.copy(),
                       rmse, r2, settings)


def _chirp_dump(c: ChirpResult) -> dict:
    return {k: (np.asarray(getattr(c, k)).tolist() if k != "settings" else c.settings)
            for k in ChirpResult.__dataclass_fields__}


def _chirp_load(d: dict) -> ChirpResult:
    kw = {k: (np.asarray(v, dtype=bool if k == "fell" else int if k in ("lengths", "n_alive") else float)
              if k != "settings" else v) for k, v in d.items()}
    return ChirpResult(**kw)


def agent_chirp(agent, profile: str = "paper", name: str | None = None, cache_dir=None, refresh: bool = False,
                **kwargs) -> ChirpResult:
    """:func:`chirp_tracking` of ``agent`` with the profile's episodes and duration (cached)."""
    prof = results.get_profile(profile)
    ctx = agent_context(agent)
    kw = {"duration": prof.chirp_duration, "episodes": prof.chirp_episodes, **CHIRP, "smooth_s": 1.0, "seed": 0,
          **kwargs}
    key = {**_base_key(agent, ctx), "kind": "chirp", "settings": kw}
    return cached("chirp", name or agent.name, prof.name, key,
                  lambda: chirp_tracking(agent.policy, physics=ctx["physics"], reference=ctx["reference"],
                                         speed_measure=ctx["speed_measure"], **kw),
                  _chirp_dump, _chirp_load, cache_dir, refresh)


# ==========================================================================================================
# Fig. 6: kinetics
# ==========================================================================================================
def _cycles_from_events(events, n: int, min_stride: int, max_stride: int | None) -> list[tuple[int, int]]:
    ev = [int(e) for e in events if 0 <= e < n]
    return [(a, b) for a, b in zip(ev[:-1], ev[1:])
            if b - a >= min_stride and (max_stride is None or b - a <= max_stride)]


def episode_kinetics(qpos: np.ndarray, qvel: np.ndarray, actions: np.ndarray, side: str = "l") -> dict:
    """Time series of one episode in the reported convention: ``{quantity: {joint: (T,)}}`` with angles (deg,
    flexion / dorsiflexion +), moments = actuator torques per kg (N m/kg, extensor / plantarflexor +,
    :func:`speedpaper.metrics.to_biomech_convention`) and powers (W/kg, torque × joint velocity in model
    coordinates, + = generation). Torque at step t is the action applied during step t, velocity the state
    after it (as recorded by :func:`speedpaper.evaluate.run_episodes`); passive springs/limits are not included."""
    ang = joint_angles_deg(qpos, side)
    tau = metrics.joint_torque(actions)                      # N m, model coordinates, clipped as MuJoCo does
    out = {"angle": ang, "moment": {}, "power": {}}
    for j in EVAL_JOINTS:
        t = tau[:, layout.ACT[f"{j}_{side}"]]
        w = qvel[:, layout.QPOS[f"{j}_{side}"]]
        out["moment"][j] = metrics.to_biomech_convention(j, t / layout.BODY_MASS_KG, "moment")
        out["power"][j] = metrics.joint_power(t, w, per_kg=True)
    return out


def episode_gait_cycles(qpos: np.ndarray, side: str = "l", cycle_event: str = "heel_strike", min_stride: int = 60,
                        max_stride: int | None = None) -> list[tuple[int, int]]:
    """Gait cycles of one episode: ``"heel_strike"`` - between heel strikes of ``side`` found from the foot
    heights (:func:`speedpaper.retarget.detect_heel_strikes`, MuJoCo forward kinematics); ``"hip_minima"`` -
    between minima of hip flexion (:func:`speedpaper.metrics.segment_cycles`, as the evaluation). Strides
    shorter than ``min_stride`` steps (0.6 s) are discarded."""
    if len(qpos) < 2 * min_stride:
        return []
    if cycle_event == "hip_minima":
        hip = joint_angles_deg(qpos, side)["hip_flexion"]
        return metrics.segment_cycles(hip, min_length=min_stride, max_length=max_stride)
    if cycle_event == "heel_strike":
        from .retarget import detect_heel_strikes

        hs = detect_heel_strikes(qpos, min_cycle_s=min_stride * 0.01)[side]
        return _cycles_from_events(hs, len(qpos), min_stride, max_stride)
    raise ValueError(f"cycle_event={cycle_event!r}: expected 'heel_strike' or 'hip_minima'")


def _long_rows(speed, per: dict, n_cycles: int, extra: dict | None = None) -> list[dict]:
    """per: {quantity: {joint: (n, 101) stacked cycles}} -> tidy rows of mean and SD per phase point."""
    rows = []
    phase = np.linspace(0.0, 100.0, N_POINTS)
    for q in QUANTITIES:
        for j in EVAL_JOINTS:
            arr = np.asarray(per[q][j]).reshape(-1, N_POINTS)
            mean = arr.mean(axis=0) if len(arr) else np.full(N_POINTS, np.nan)
            sd = arr.std(axis=0, ddof=1) if len(arr) >= 2 else np.full(N_POINTS, np.nan)
            for k in range(N_POINTS):
                rows.append({"speed": float(speed), "quantity": q, "joint": j, "phase": float(phase[k]),
                             "mean": float(mean[k]), "sd": float(sd[k]), "n_cycles": int(n_cycles), **(extra or {})})
    return rows


def kinetics_cycles(policy, speeds=layout.PAPER_SPEEDS, episodes: int = 50, horizon: int = 1000,
                    physics: str = "faithful", reference=None, speed_measure: str = "pelvis", seed: int = 0,
                    side: str = "l", cycle_event: str = "heel_strike", min_stride: int = 60,
                    max_stride: int | None = None) -> pd.DataFrame:
    """Mean gait cycle of joint angle, moment per kg and power per kg of ``side`` (hip, knee, ankle) per speed
    (paper Fig. 6: 50 episodes per speed), from stochastic-policy episodes run one speed at a time.

    Returns a tidy table: ``speed, quantity (angle|moment|power), joint, phase (0..100 %), mean, sd, n_cycles``
    (SD over the pooled cycles of all episodes; NaN rows where a speed has no valid stride)."""
    rows = []
    for k, v in enumerate(speeds):
        v = round(float(v), 2)
        ro = run_episodes(policy, np.full(int(episodes), v), horizon=horizon, physics=physics, reference=reference,
                          seed=seed + 1000 * k, speed_measure=speed_measure)
        stacked = {q: {j: [] for j in EVAL_JOINTS} for q in QUANTITIES}
        n, kept_steps, all_steps = 0, [], []
        for i in range(int(episodes)):
            L = int(ro.lengths[i])
            q_ep, qd_ep, a_ep = ro.qpos[:L, i], ro.qvel[:L, i], ro.actions[:L, i]
            every = episode_gait_cycles(q_ep, side, cycle_event, ALL_CYCLES_MIN_STRIDE, max_stride)
            all_steps += [b - a for a, b in every]
            cyc = episode_gait_cycles(q_ep, side, cycle_event, min_stride, max_stride)
            kept_steps += [b - a for a, b in cyc]
            if not cyc:
                continue
            series = episode_kinetics(q_ep, qd_ep, a_ep, side)
            for q in QUANTITIES:
                for j in EVAL_JOINTS:
                    stacked[q][j].append(metrics.resample_cycles(series[q][j], cyc, N_POINTS))
            n += len(cyc)
        per = {q: {j: (np.concatenate(stacked[q][j]) if stacked[q][j] else np.zeros((0, N_POINTS)))
                   for j in EVAL_JOINTS} for q in QUANTITIES}
        rows += _long_rows(v, per, n, cycle_statistics(kept_steps, all_steps, physics_profile(physics).control_dt))
    return pd.DataFrame(rows)


ALL_CYCLES_MIN_STRIDE = 2     # "every cycle": no minimum duration (as speedpaper.evaluate.ALL_STRIDES_MIN_LENGTH)


def cycle_statistics(kept_steps, all_steps, control_dt: float) -> dict:
    """Durations of one speed's gait cycles: ``stride_s`` / ``stride_all_s`` the median duration (s) of the kept
    cycles (>= the minimum stride) / of every cycle of the chosen event; ``n_cycles_all``; ``kept_fraction``
    (kept / every); ``stride_cv_all`` the coefficient of variation (SD / mean) of every cycle's duration - a
    regular gait has a small one (the data set's cycles are regular by construction)."""
    k = np.asarray(kept_steps, dtype=float) * control_dt
    a = np.asarray(all_steps, dtype=float) * control_dt
    return {"n_cycles_all": int(len(a)),
            "kept_fraction": float(len(k) / len(a)) if len(a) else np.nan,
            "stride_s": float(np.median(k)) if len(k) else np.nan,
            "stride_all_s": float(np.median(a)) if len(a) else np.nan,
            "stride_cv_all": float(a.std(ddof=1) / a.mean()) if len(a) >= 2 else np.nan}


def agent_cycle_table(kin: pd.DataFrame) -> pd.DataFrame:
    """One row per speed of :func:`kinetics_cycles`' cycle columns (``n_cycles`` and :func:`cycle_statistics`)."""
    cols = ["speed", "n_cycles", "n_cycles_all", "kept_fraction", "stride_s", "stride_all_s", "stride_cv_all"]
    return kin[[c for c in cols if c in kin]].drop_duplicates("speed").reset_index(drop=True)


def agent_kinetics(agent, profile: str = "paper", name: str | None = None, cache_dir=None, refresh: bool = False,
                   **kwargs) -> pd.DataFrame:
    """:func:`kinetics_cycles` of ``agent`` (cached); defaults: the profile's speeds and horizon, 50 episodes
    per speed in ``paper`` (the paper's Fig. 6), ``trials × episodes`` in ``smoke``."""
    prof = results.get_profile(profile)
    ctx = agent_context(agent)
    kw = {"speeds": [round(float(v), 2) for v in prof.speeds],
          "episodes": 50 if prof.name == "paper" else prof.trials * prof.episodes, "horizon": prof.horizon,
          "seed": 0, "side": "l", "cycle_event": "hip_minima", "min_stride": 60, "max_stride": None, **kwargs}
    kw["speeds"] = [round(float(v), 2) for v in kw["speeds"]]
    key = {**_base_key(agent, ctx), "kind": "kinetics", "settings": kw}
    return cached("kinetics", name or agent.name, prof.name, key,
                  lambda: kinetics_cycles(agent.policy, physics=ctx["physics"], reference=ctx["reference"],
                                          speed_measure=ctx["speed_measure"], **kw),
                  df_to_json, df_from_json, cache_dir, refresh)


def fukuchi_kinetics_files() -> dict:
    """``{(subject, level): path}`` of the shipped Fukuchi ``WBDSxxwalkTyyknt.txt`` files."""
    import re

    from .data.fukuchi import DEFAULT_ROOTS

    pat = re.compile(r"^WBDS(\d+)walkT(\d+)knt\.txt$")
    out = {}
    for root in DEFAULT_ROOTS:
        for p in sorted(Path(root).glob("*knt.txt")):
            m = pat.match(p.name)
            if m:
                out.setdefault((f"{int(m.group(1)):02d}", f"T{int(m.group(2)):02d}"), p)
    return out


def read_fukuchi_moments(path, side: str = "l") -> dict:
    """Sagittal moments (N m/kg, Fukuchi's own sign) of one side: ``{joint: (101,)}``.

    Reads only the moment columns with :func:`speedpaper.data.fukuchi.load_fukuchi_moments` (the files of
    subjects 38-42 leave the ground-reaction forces empty in swing); they must be finite, 101 rows."""
    from .data.errors import GaitDataError
    from .data.fukuchi import load_fukuchi_moments

    cols = {j: f"{side.upper()}{c}" for j, c in FUKUCHI_MOMENT_COLUMN.items()}
    df = load_fukuchi_moments(path, columns=tuple(cols.values()))
    out = {}
    for j, c in cols.items():
        y = pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=float)
        if y.shape != (N_POINTS,) or not np.all(np.isfinite(y)):
            raise GaitDataError(path, f"expected {N_POINTS} finite moment values", column=c)
        out[j] = y
    return out


def _periodic_derivative(y101: np.ndarray, period_s: float) -> np.ndarray:
    """d/dt of a 101-point cycle (0..100 %, last = first) over a stride of ``period_s`` s, central differences
    with wrap-around."""
    y = np.asarray(y101, dtype=float)[:-1]
    d = (np.roll(y, -1) - np.roll(y, 1)) / 2.0 / (period_s / (N_POINTS - 1))
    return np.append(d, d[0])


def _roll_to(y101: np.ndarray, k: int) -> np.ndarray:
    y = np.asarray(y101, dtype=float)[:-1]
    r = np.roll(y, -int(k))
    return np.append(r, r[0])


def dataset_kinetics(side: str = "l", subjects=None,
                     cycle_event: str = "heel_strike") -> tuple[pd.DataFrame, pd.DataFrame]:
    """The Fukuchi et al. 2018 subjects with joint moments (shipped ``*knt.txt``): per treadmill level, the
    subject-average cycle of joint angle (deg), moment (N m/kg) and power (W/kg) of ``side``, in the reported
    convention (flexion / dorsiflexion +; extensor / plantarflexor moment +, see
    :data:`FUKUCHI_MOMENT_SIGN`; power + = generation).

    **Stride time (assumed):** the files are per-cent of the cycle and carry no cadence, so angular velocity
    needs a stride duration. It is taken from :func:`speedpaper.retarget.retarget_trial`'s relation T = S / v
    (S: the no-slip stride length the model's legs cover with the subject's angles, v: the trial's treadmill
    speed), the same rule that timed the training reference. Power = moment × dθ/dt (model coordinates).

    ``cycle_event="hip_minima"`` re-cuts each mean cycle at its hip-flexion minimum (as the evaluation cuts the
    agent); default: heel strike, as the data. Returns ``(curves, trials)``: a tidy table like
    :func:`kinetics_cycles` (``speed`` = the level's mean speed, plus ``group`` and ``n_subjects``; ``sd``
    across subjects) and the per-trial table with the assumed stride times."""
    from .data.fukuchi import load_fukuchi
    from .retarget import retarget_trial

    files = fukuchi_kinetics_files()
    subj = sorted({s for s, _ in files})
    if subjects is not None:
        subj = [s for s in subj if s in {f"{int(x):02d}" for x in subjects}]
    cycles = load_fukuchi(subjects=subj, missing="keep")
    trows, per_trial = [], []
    for i, r in cycles.trials.iterrows():
        key = (str(r["subject"]), str(r["group"]))
        if key not in files:
            continue
        speed = float(r["speed"])
        _, facts = retarget_trial(cycles.curves[i], cycles.coords, speed, n_cycles=1)
        T = float(facts["stride_time_s"])
        mom = read_fukuchi_moments(files[key], side)
        series = {"angle": {}, "moment": {}, "power": {}}
        for j in EVAL_JOINTS:
            ang_model = cycles.curves[i][cycles.coords.index(f"{j}_{side}")]          # deg, model coordinates
            m_rep = FUKUCHI_MOMENT_SIGN[j] * mom[j]                                    # reported convention
            m_model = metrics.biomech_sign(j, "moment") * m_rep
            omega = _periodic_derivative(np.radians(ang_model), T)                     # rad/s, model coordinates
            series["angle"][j] = np.degrees(metrics.to_biomech_convention(j, np.radians(ang_model)))
            series["moment"][j] = m_rep
            series["power"][j] = metrics.joint_power(m_model, omega)                   # W/kg (moment is per kg)
        if cycle_event == "hip_minima":
            k = int(np.argmin(series["angle"]["hip_flexion"][:-1]))
            series = {q: {j: _roll_to(v, k) for j, v in d.items()} for q, d in series.items()}
        elif cycle_event != "heel_strike":
            raise ValueError(f"cycle_event={cycle_event!r}: expected 'heel_strike' or 'hip_minima'")
        per_trial.append((key[1], speed, series))
        trows.append({"subject": key[0], "group": key[1], "speed": speed, "stride_time_s": T,
                      "stride_length_m": float(facts["stride_length_m"]), "cadence_steps_min": 120.0 / T,
                      "file": files[key].name})
    trials = pd.DataFrame(trows)
    rows = []
    for g in sorted(trials["group"].unique()):
        items = [s for grp, _, s in per_trial if grp == g]
        v = float(trials.loc[trials["group"] == g, "speed"].mean())
        per = {q: {j: np.stack([s[q][j] for s in items]) for j in EVAL_JOINTS} for q in QUANTITIES}
        rows += _long_rows(round(v, 3), per, len(items), {"group": g, "n_subjects": len(items)})
    return pd.DataFrame(rows), trials


def _curve(df: pd.DataFrame, speed: float, quantity: str, joint: str) -> np.ndarray:
    d = df[(df["speed"] == speed) & (df["quantity"] == quantity) & (df["joint"] == joint)]
    return d.sort_values("phase")["mean"].to_numpy()


def kinetics_comparison(agent: pd.DataFrame, dataset: pd.DataFrame, tolerance: float = 0.06) -> pd.DataFrame:
    """RMSE and R² (agent mean cycle vs data-set mean cycle) per quantity and joint, at each data-set level whose
    mean speed lies within ``tolerance`` m/s of an agent speed with a valid stride; plus the peak-to-peak ranges."""
    rows = []
    if agent.empty or dataset.empty:
        return pd.DataFrame(rows)
    a_speeds = np.array(sorted(agent.loc[agent["n_cycles"] > 0, "speed"].unique()))
    for v_d in sorted(dataset["speed"].unique()):
        if not len(a_speeds):
            break
        v_a = a_speeds[np.argmin(np.abs(a_speeds - v_d))]
        if abs(v_a - v_d) > tolerance:
            continue
        for q in QUANTITIES:
            for j in EVAL_JOINTS:
                ya = _curve(agent, v_a, q, j)
                yd = _curve(dataset, v_d, q, j)
                if not (np.isfinite(ya).all() and np.isfinite(yd).all()):
                    continue
                rows.append({"dataset_speed": v_d, "agent_speed": v_a, "quantity": q, "joint": j,
                             "unit": QUANTITY_UNITS[q], "rmse": metrics.rmse(yd, ya),
                             "r2": metrics.r_squared(yd, ya) if np.ptp(yd) > 0 else np.nan,
                             "agent_range": float(np.ptp(ya)), "dataset_range": float(np.ptp(yd))})
    return pd.DataFrame(rows)


# ==========================================================================================================
# Fig. 4: snapshots
# ==========================================================================================================
@dataclass
class Snapshots:
    """``images``: (H, W, 3) uint8 frames; ``steps``: their time steps; ``length``: episode length; ``fell``."""

    images: list
    steps: list
    length: int
    fell: bool
    from_cycle: bool


def gait_snapshots(agent, speed: float = layout.ROOT_SPEED, n_frames: int = 6, width: int = 240,
                   height: int = 240, horizon: int = 400, seed: int = 0, min_stride: int = 60) -> Snapshots:
    """Render ``n_frames`` frames of one stochastic episode of ``agent`` at ``speed`` (headless MuJoCo,
    :func:`speedpaper.render.render_states`): evenly over the episode's last complete gait cycle (hip-flexion
    minima, >= ``min_stride`` steps), or over the whole episode when it has none (e.g. it fell). The forward
    and lateral pelvis positions, which the rollout does not record, are integrated from the pelvis velocity."""
    from .model import load_model
    from .render import render_states

    ctx = agent_context(agent)
    ro = run_episodes(agent.policy, [float(speed)], horizon=horizon, physics=ctx["physics"],
                      reference=ctx["reference"], seed=seed, speed_measure=ctx["speed_measure"])
    L = int(ro.lengths[0])
    q = ro.qpos[:L, 0].copy()
    dt = 0.01
    for name in ("pelvis_tx", "pelvis_tz"):
        q[:, layout.QPOS[name]] = np.cumsum(ro.qvel[:L, 0, layout.QPOS[name]]) * dt
    cyc = episode_gait_cycles(q, "l", "hip_minima", min_stride) if L >= 2 * min_stride else []
    if cyc:
        a, b = cyc[-1]
        steps = np.linspace(a, b, n_frames, endpoint=False)
    else:
        steps = np.linspace(0, max(L - 1, 0), n_frames)
    steps = sorted({int(round(s)) for s in steps})
    images = render_states(load_model(ctx["physics"]), q[steps], width=width, height=height)
    return Snapshots(images, steps, L, bool(ro.fell[0]), bool(cyc))
