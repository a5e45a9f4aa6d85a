"""Synthetic speed-dependent expert data (paper Methods B, Results A, Fig. 2).

Pipeline::

    GaitCycles (multi-speed data, one mean cycle per subject x speed)
        -> SpeedCurves (subject averages per speed)            GaitCycles.average_by_speed
        -> SpeedModel  (21 control points x coordinate, OLS)   fit_speed_model
    ReferenceMotion (single speed, full model states)         speedpaper.retarget.default_reference
        -> ExpertData  (states at each target speed)           synthesize
    default_expert_data() does all of it on the embedded Fukuchi data (cached on disk).

The speed model (paper): per coordinate and control point k (21 points: 0, 5, ..., 95 % and the last sample,
100 %), angle_k(v) = a_k + b_k (v - v_root) [+ c_k (v - v_root)^2 with ``order=2``], fitted with statsmodels
OLS on the subject-averaged cycles of each speed (``fit_on="averages"``, the paper's) or on every trial
(``"trials"``). Slopes, intercepts, 95 % confidence intervals and R^2 are kept. The phase of each control
point is modelled the same way ("phase and angle each"); for time-normalised cycles it is exactly constant,
so the phase terms are zero.

Quirks of the original (MetaMobilityLabCMU/speed-adaptive-agent), kept or fixed deliberately:

* **kept** - cadence: every synthetic speed keeps the reference's cycle durations (``cadence="reference"``);
  ``cadence="no_slip"`` (beyond the paper) instead stretches time so the legs' no-slip speed equals v.
* **kept** - velocities by differentiating positions at 0.01 s (periodic central differences here).
* **kept** - root speed 1.25 m/s and 13 targets 0.65 ... 1.85 m/s.
* **fixed** - the original added the phase model (in %) to *sample indices*; here phases stay in % and are
  converted to sample positions of each base cycle.
* **fixed** - the original cut its base cycles at hip-flexion peaks (late swing), not heel strikes; here the
  base's heel strikes are known (retargeted reference) or detected from the feet (LocoMuJoCo recording).
* **fixed** - the original replaced each base cycle by a PCHIP through 21 shifted points (losing the detail
  between points) and added the regression *intercept* (the residual of the observed 1.25 m/s curve), so
  even v = 1.25 m/s changed the base. Default here (``reconstruction="deviation"``): base + a periodic PCHIP
  of the deviations ``angle(v) - angle(v_root)``, exact at the root speed. ``reconstruction="points"`` with
  ``anchor="observed"`` reproduces the original.
* **changed** - the original rescaled ``pelvis_tx`` by v/1.25 and modelled ``pelvis_ty`` like a joint; here
  both are recomputed from the synthetic leg motion at each speed (lowest foot on the floor, no-slip forward
  velocity rescaled to mean v), so every expert state keeps the feet at the floor.
* The lumbar joints absorb modelled pelvis changes, so the torso keeps the reference's world orientation
  (our reference has no measured lumbar motion).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.interpolate import PchipInterpolator

from . import layout
from .gait_data import (ALL_COORDS, N_PHASE, PHASE, SAGITTAL_COORDS, GaitCycles, SpeedCurves, coord_side,
                        joint_family)
from .checkpoint import save_npz, to_jsonable
from .reference import ReferenceMotion

CONTROL_PHASES = np.array([5.0 * k for k in range(20)] + [100.0])   # %, 21 points
CONTROL_INDEX = np.rint(CONTROL_PHASES).astype(int)                 # on the 101-point grid
ROOT_SPEED = layout.ROOT_SPEED
PAPER_SPEEDS = layout.PAPER_SPEEDS
EVAL_JOINTS = ("hip_flexion", "knee_angle", "ankle_angle")
FORMAT = "speedpaper-expert/1"
PAPER_QUALITY = {"rmse_deg_mean": 8.10, "rmse_deg_sd": 0.16, "r2": 0.59}


# ==========================================================================================================
# Speed model
# ==========================================================================================================
@dataclass
class SpeedModel:
    """Per coordinate and control point: polynomial in (v - root_speed) for angle (deg) and phase (%).

    ``angle_coef[c, k, :]`` = (intercept, slope[, quadratic]); ``*_ci[c, k, :, 0/1]`` the 95 % bounds.
    """

    coords: tuple[str, ...]
    root_speed: float
    order: int
    angle_coef: np.ndarray
    angle_ci: np.ndarray
    angle_r2: np.ndarray
    phase_coef: np.ndarray
    phase_ci: np.ndarray
    speeds: np.ndarray                      # speeds the model was fitted on (group means), m/s
    observed_root: np.ndarray | None = None  # (C, 21) observed control points at the group nearest the root
    meta: dict = field(default_factory=dict)

    def _powers(self, v) -> np.ndarray:
        x = np.asarray(v, dtype=np.float64) - self.root_speed
        return np.stack([x ** p for p in range(self.order + 1)], axis=-1)

    def predict(self, coord: str, v) -> np.ndarray:
        """Absolute control-point angles (deg) at speed(s) ``v``: (..., 21)."""
        i = self.coords.index(coord)
        return np.einsum("kp,...p->...k", self.angle_coef[i], self._powers(v))

    def deviation(self, coord: str, v: float, anchor: str = "model") -> tuple[np.ndarray, np.ndarray]:
        """(angle deviation deg, phase deviation %) at the 21 control points for speed ``v``.

        ``anchor="model"``: relative to the model at the root speed (zero at v = root_speed).
        ``anchor="observed"`` (original): relative to the observed curve nearest the root speed, i.e.
        slope * (v - root) + intercept of a fit to deviations from that curve.
        """
        i = self.coords.index(coord)
        pw = self._powers(v)
        ang = self.angle_coef[i] @ pw
        ph = self.phase_coef[i] @ pw
        if anchor == "model":
            ang = ang - self.angle_coef[i, :, 0]
            ph = ph - self.phase_coef[i, :, 0]
        elif anchor == "observed":
            if self.observed_root is None:
                raise ValueError("anchor='observed' needs the observed root-speed curve")
            ang = ang - self.observed_root[i]
            ph = ph - CONTROL_PHASES
        else:
            raise ValueError(f"anchor={anchor!r}: expected 'model' or 'observed'")
        return ang, ph

    def table(self) -> pd.DataFrame:
        """Coefficients as a long table (one row per coordinate x control point)."""
        rows = []
        names = ["intercept", "slope", "quadratic"][: self.order + 1]
        for i, c in enumerate(self.coords):
            for k, p in enumerate(CONTROL_PHASES):
                r = {"coordinate": c, "control_point": k, "phase_percent": p, "r2": self.angle_r2[i, k]}
                for j, nm in enumerate(names):
                    r[nm] = self.angle_coef[i, k, j]
                    r[f"{nm}_ci_low"], r[f"{nm}_ci_high"] = self.angle_ci[i, k, j]
                rows.append(r)
        return pd.DataFrame(rows)

    def to_json(self) -> dict:
        return {"coords": list(self.coords), "root_speed": self.root_speed, "order": self.order,
                "angle_coef": self.angle_coef.tolist(), "phase_coef": self.phase_coef.tolist(),
                "speeds": self.speeds.tolist(), "meta": self.meta}


def _ols(y: np.ndarray, X: np.ndarray):
    import warnings

    import statsmodels.api as sm

    with warnings.catch_warnings(), np.errstate(divide="ignore", invalid="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)   # exact fits (zero residual) in tests
        res = sm.OLS(y, X).fit()
        ci = np.asarray(res.conf_int(alpha=0.05))
        r2 = float(res.rsquared) if np.var(y) > 1e-12 else float("nan")
    return np.asarray(res.params), ci, r2


def fit_speed_model(data: GaitCycles | SpeedCurves, coords=None, root_speed: float = ROOT_SPEED, order: int = 1,
                    fit_on: str = "averages") -> SpeedModel:
    """Fit the 21-point speed model per coordinate (statsmodels OLS).

    ``coords`` default: every coordinate the data provide for all speeds. ``order`` 1 (paper) or 2.
    """
    if order not in (1, 2):
        raise ValueError(f"order={order!r}: expected 1 (linear, paper) or 2 (quadratic)")
    if fit_on not in ("averages", "trials"):
        raise ValueError(f"fit_on={fit_on!r}: expected 'averages' or 'trials'")
    avg = data if isinstance(data, SpeedCurves) else data.average_by_speed()
    if fit_on == "trials":
        if not isinstance(data, GaitCycles):
            raise ValueError("fit_on='trials' needs GaitCycles")
        speeds = data.trials["speed"].to_numpy(float)
        curves = data.curves
    else:
        speeds, curves = avg.speeds, avg.curves
    if len(np.unique(np.round(speeds, 3))) < order + 1:
        from .data.errors import GaitDataError

        src = data.meta.get("source") if isinstance(data, GaitCycles) else None
        raise GaitDataError(src, f"{len(np.unique(np.round(speeds, 3)))} distinct speed(s): an order-{order} "
                                 f"speed model needs at least {order + 1}")
    all_coords = avg.coords
    if coords is None:
        coords = tuple(c for c in all_coords if np.isfinite(avg.coord(c)).all())
    coords = tuple(coords)
    C, K, P = len(coords), len(CONTROL_PHASES), order + 1
    acoef, aci, ar2 = np.zeros((C, K, P)), np.zeros((C, K, P, 2)), np.zeros((C, K))
    pcoef, pci = np.zeros((C, K, P)), np.zeros((C, K, P, 2))
    x = speeds - root_speed
    for i, c in enumerate(coords):
        y_all = curves[:, all_coords.index(c), :][:, CONTROL_INDEX]
        ok = np.isfinite(y_all).all(axis=1)
        if len(np.unique(np.round(speeds[ok], 3))) < P:
            raise ValueError(f"coordinate {c}: fewer than {P} speeds with data")
        X = np.stack([x[ok] ** p for p in range(P)], axis=1)
        for k in range(K):
            acoef[i, k], aci[i, k], ar2[i, k] = _ols(y_all[ok, k], X)
            # control-point phases of time-normalised cycles are constant: exact fit, zero-width interval
            pcoef[i, k, 0] = CONTROL_PHASES[k]
            pci[i, k, 0] = CONTROL_PHASES[k]
    g = avg.group_index(root_speed)
    observed = np.stack([avg.coord(c)[g, CONTROL_INDEX] for c in coords])
    meta = {"fit_on": fit_on, "groups": list(avg.groups), "group_speeds": avg.speeds.tolist(),
            "root_group": avg.groups[g], "root_group_speed": float(avg.speeds[g]),
            "n_subjects": avg.n_subjects[:, [all_coords.index(c) for c in coords]].max(axis=1).tolist(),
            "source": data.meta.get("source") if isinstance(data, GaitCycles) else None}
    return SpeedModel(coords, float(root_speed), order, acoef, aci, ar2, pcoef, pci, np.asarray(speeds, float),
                      observed, meta)


# ==========================================================================================================
# Curve synthesis (periodic PCHIP)
# ==========================================================================================================
def periodic_pchip(phases: np.ndarray, values: np.ndarray, period: float = 100.0) -> PchipInterpolator:
    """PCHIP through control points of a periodic function (phases in [0, period], the last may equal period).

    The knots are extended by three points on each side by periodic wrap, so the interpolant's slope at
    0 % and 100 % agree; PCHIP (shape-preserving, no overshoot) as the original.
    """
    p = np.asarray(phases, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if p[-1] >= period - 1e-9:                  # merge the 100 % point with 0 % (periodicity)
        v = v.copy()
        v0 = 0.5 * (v[0] + v[-1])
        p, v = p[:-1], np.concatenate([[v0], v[1:-1]])
    order = np.argsort(p)
    p, v = p[order], v[order]
    ext_p = np.concatenate([p[-3:] - period, p, p[:3] + period, [p[3] + period]])
    ext_v = np.concatenate([v[-3:], v, v[:3], [v[3]]])
    keep = np.concatenate([[True], np.diff(ext_p) > 1e-9])
    return PchipInterpolator(ext_p[keep], ext_v[keep], extrapolate=True)


def synthesize_cycle(base: np.ndarray, dev_angle: np.ndarray, dev_phase: np.ndarray | None = None,
                     reconstruction: str = "deviation") -> np.ndarray:
    """Transform one periodic base cycle (n samples at phases 100*i/n, the next heel strike excluded).

    ``deviation``: base(p - dphase(p)) + dangle(p) with periodic PCHIP deviation fields (exact base when the
    deviations are zero). ``points`` (original): PCHIP through the 21 base control points moved by the
    deviations (phase deviations in % of the cycle, not in samples).
    """
    base = np.asarray(base, dtype=np.float64)
    n = len(base)
    ph = np.arange(n) * 100.0 / n
    dp = np.zeros(len(CONTROL_PHASES)) if dev_phase is None else np.asarray(dev_phase, dtype=np.float64)
    if reconstruction == "deviation":
        warp = periodic_pchip(CONTROL_PHASES, dp)(ph) if np.any(dp) else 0.0
        src = base if np.isscalar(warp) else _periodic_eval(base, (ph - warp) % 100.0)
        return src + periodic_pchip(CONTROL_PHASES, dev_angle)(ph)
    if reconstruction == "points":
        pts = _periodic_eval(base, CONTROL_PHASES[:-1])
        last = base[-1]                                           # the original's "last sample"
        cp = np.concatenate([CONTROL_PHASES[:-1], [100.0 * (n - 1) / n]]) + dp
        cv = np.concatenate([pts, [last]]) + dev_angle
        order = np.argsort(cp)
        return PchipInterpolator(cp[order], cv[order], extrapolate=True)(ph)
    raise ValueError(f"reconstruction={reconstruction!r}: expected 'deviation' or 'points'")


def _periodic_eval(cycle: np.ndarray, phases: np.ndarray) -> np.ndarray:
    """Linear-periodic interpolation of a sampled cycle at phases (%)."""
    n = len(cycle)
    x = np.arange(n + 1) * 100.0 / n
    return np.interp(np.asarray(phases) % 100.0, x, np.append(cycle, cycle[0]))


def synthesize_curve(base_101: np.ndarray, model: SpeedModel, coord: str, v: float, anchor: str = "model",
                     reconstruction: str = "deviation") -> np.ndarray:
    """A 101-point data-set cycle (deg) transformed to speed ``v`` (used for the quality evaluation)."""
    base = np.asarray(base_101, dtype=np.float64)
    ph = np.linspace(0, 100, 101)
    closed = base[:-1] - (base[-1] - base[0]) * ph[:-1] / 100.0
    drift = (base[-1] - base[0]) * ph / 100.0
    da, dp = model.deviation(coord, v, anchor)
    out = synthesize_cycle(closed, da, dp, reconstruction)
    return np.append(out, out[0]) + drift


# ==========================================================================================================
# Expert data
# ==========================================================================================================
class ExpertData:
    """Expert states per target speed in the environment's kinematic observation layout.

    ``states(v)``: float32 (N, 36) = qpos[2:] (17) then qvel (19), radians / m / m/s
    (:data:`speedpaper.layout.OBS_NAMES` [:36]). ``segments(v)``: [start, stop) rows of contiguous motion (no
    transition across a seam); ``heel_strikes(v, side)``: rows where that heel strikes.
    """

    def __init__(self, states: dict, segments: dict | None = None, heel_strikes: dict | None = None,
                 meta: dict | None = None):
        self._states = {}
        for v, s in states.items():
            s = np.asarray(s, dtype=np.float32)
            if s.ndim != 2 or s.shape[1] != layout.KINEMATIC_OBS_DIM:
                raise ValueError(f"ExpertData: states at {v} m/s have shape {s.shape}; expected (N, "
                                 f"{layout.KINEMATIC_OBS_DIM})")
            if not np.isfinite(s).all():
                raise ValueError(f"ExpertData: states at {v} m/s contain NaN or inf")
            self._states[round(float(v), 2)] = s
        if not self._states:
            raise ValueError("ExpertData: no speeds")
        self._segments = {round(float(v), 2): np.asarray(x, dtype=np.int64).reshape(-1, 2)
                          for v, x in (segments or {}).items()}
        self._hs = {round(float(v), 2): {s: np.asarray(h.get(s, []), dtype=np.int64) for s in ("r", "l")}
                    for v, h in (heel_strikes or {}).items()}
        self.meta = dict(meta or {})

    @property
    def speeds(self) -> tuple[float, ...]:
        return tuple(sorted(self._states))

    def _key(self, speed) -> float:
        key = round(float(speed), 2)
        if key not in self._states:
            raise KeyError(f"no expert data at {speed} m/s; available: {self.speeds}")
        return key

    def states(self, speed) -> np.ndarray:
        return self._states[self._key(speed)]

    def segments(self, speed) -> np.ndarray:
        key = self._key(speed)
        return self._segments.get(key, np.array([[0, len(self._states[key])]], dtype=np.int64))

    def heel_strikes(self, speed, side: str = "l") -> np.ndarray:
        key = self._key(speed)
        if side not in ("r", "l"):
            raise ValueError(f"side={side!r}: expected 'r' or 'l'")
        return self._hs.get(key, {}).get(side, np.zeros(0, dtype=np.int64))

    def __len__(self) -> int:
        return len(self._states)

    def save(self, path) -> None:
        """Atomic ``.npz`` (no pickle): per-speed arrays and the metadata as a JSON string."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {"speeds": np.array(self.speeds, dtype=np.float64),
                  "obs_names": np.array(layout.OBS_NAMES[: layout.KINEMATIC_OBS_DIM]),
                  "format": np.array(FORMAT), "meta_json": np.array(json.dumps(_jsonable(self.meta)))}
        for i, v in enumerate(self.speeds):
            arrays[f"states_{i:02d}"] = self._states[v]
            arrays[f"segments_{i:02d}"] = self.segments(v)
            arrays[f"hs_r_{i:02d}"] = self.heel_strikes(v, "r")
            arrays[f"hs_l_{i:02d}"] = self.heel_strikes(v, "l")
        save_npz(path, **arrays)

    @classmethod
    def load(cls, path) -> "ExpertData":
        path = Path(path)
        try:
            z = np.load(path, allow_pickle=False)
        except (OSError, EOFError, ValueError) as exc:
            raise ValueError(f"{path}: cannot read expert data ({exc})") from exc
        with z:
            files = set(z.files)
            if "speeds" not in files or "format" not in files or str(z["format"]) != FORMAT:
                raise ValueError(f"{path}: not a speedpaper expert-data file (expected format {FORMAT!r})")
            names = tuple(str(x) for x in z["obs_names"])
            if names != tuple(layout.OBS_NAMES[: layout.KINEMATIC_OBS_DIM]):
                raise ValueError(f"{path}: observation layout differs from speedpaper.layout.OBS_NAMES[:36]")
            speeds = [float(v) for v in z["speeds"]]
            states, segs, hs = {}, {}, {}
            for i, v in enumerate(speeds):
                for key in (f"states_{i:02d}", f"segments_{i:02d}", f"hs_r_{i:02d}", f"hs_l_{i:02d}"):
                    if key not in files:
                        raise ValueError(f"{path}: missing array {key!r} for {v} m/s")
                states[v] = z[f"states_{i:02d}"]
                segs[v] = z[f"segments_{i:02d}"]
                hs[v] = {"r": z[f"hs_r_{i:02d}"], "l": z[f"hs_l_{i:02d}"]}
            try:
                meta = json.loads(str(z["meta_json"]))
            except (KeyError, json.JSONDecodeError) as exc:
                raise ValueError(f"{path}: metadata is not valid JSON ({exc})") from exc
        return cls(states, segs, hs, meta)


_jsonable = to_jsonable


def _frame_phases(n: int, segments, heel_strikes, periodic: bool) -> np.ndarray:
    """Phase (%) of each frame in the cycle of the given heel strikes; NaN where no cycle is defined."""
    out = np.full(n, np.nan)
    hs = np.asarray(heel_strikes, dtype=int)
    for a, b in segments:
        h = hs[(hs >= a) & (hs < b)]
        if h.size == 0:
            continue
        if periodic:
            ext = np.concatenate([h - (b - a), h, h + (b - a)])
        else:
            if h.size < 2:
                continue
            ext = h
        t = np.arange(a, b)
        j = np.searchsorted(ext, t, side="right") - 1
        ok = (j >= 0) & (j < len(ext) - 1)
        out[t[ok]] = 100.0 * (t[ok] - ext[j[ok]]) / (ext[j[ok] + 1] - ext[j[ok]])
    return out


def _cycles(segments, heel_strikes, periodic: bool) -> list[tuple[int, int, bool]]:
    """(start, stop, wraps) complete cycles; with periodic segments the last cycle ends at the segment end."""
    out = []
    hs = np.asarray(heel_strikes, dtype=int)
    for a, b in segments:
        h = list(hs[(hs >= a) & (hs < b)])
        for s, e in zip(h[:-1], h[1:]):
            out.append((int(s), int(e), False))
        if periodic and h:
            out.append((int(h[-1]), int(h[0] + (b - a)), True))
    return out


def synthesize(reference: ReferenceMotion, model: SpeedModel, speeds=PAPER_SPEEDS, *, anchor: str = "model",
               reconstruction: str = "deviation", cadence: str = "reference", base_speed: str = "segment",
               coords=None) -> ExpertData:
    """Expert data at each speed from a single-speed reference (needs heel strikes and segments in meta).

    ``base_speed``: the speed each reference segment is taken to walk at: ``"segment"`` (default; its own trial
    speed, ``meta["segment_speeds_m_per_s"]``, so a subject recorded at 1.05 m/s gets the model's full change
    from 1.05 to v) or ``"root"`` (the paper's: the base is the root speed). ``anchor="observed"`` implies the
    paper's base-as-root semantics.
    """
    from . import retarget

    if base_speed not in ("segment", "root"):
        raise ValueError(f"base_speed={base_speed!r}: expected 'segment' or 'root'")
    if cadence not in ("reference", "no_slip"):
        raise ValueError(f"cadence={cadence!r}: expected 'reference' (paper) or 'no_slip'")
    meta_ref = reference.meta
    for key in ("segments", "cycle_starts", "cycle_starts_left"):
        if key not in meta_ref:
            raise ValueError(f"reference: meta[{key!r}] is required (heel strikes and segments); build it with "
                             "speedpaper.retarget")
    periodic = bool(meta_ref.get("periodic_segments", False))
    if cadence == "no_slip" and not periodic:
        raise ValueError("cadence='no_slip' needs a reference of whole periodic cycles")
    segs0 = [tuple(map(int, s)) for s in meta_ref["segments"]]
    hs0 = {"r": list(meta_ref["cycle_starts"]), "l": list(meta_ref["cycle_starts_left"])}
    coords = tuple(c for c in (coords or model.coords) if c in layout.QPOS)
    phases = {s: _frame_phases(len(reference), segs0, hs0[s], periodic) for s in ("r", "l")}
    if not periodic:   # keep only frames inside complete cycles of both feet
        keep = np.isfinite(phases["r"]) & np.isfinite(phases["l"])
    else:
        keep = np.ones(len(reference), bool)
    dt = reference.dt
    speeds = sorted({round(float(v), 2) for v in speeds})
    seg_speeds = meta_ref.get("segment_speeds_m_per_s") or [reference.mean_forward_speed()] * len(segs0)
    base_speeds = [float(b) for b in seg_speeds] if base_speed == "segment" else [model.root_speed] * len(segs0)
    states, seg_out, hs_out, diag = {}, {}, {}, {}
    for v in speeds:
        q = reference.qpos.copy()
        pelvis_change = {}
        for c in coords:
            j = layout.QPOS[c]
            side = coord_side(c)
            new = q[:, j].copy()
            for k, (a, b) in enumerate(segs0):
                da, dp = model.deviation(c, v, anchor)
                if anchor == "model":
                    da0, dp0 = model.deviation(c, base_speeds[k], anchor)
                    da, dp = da - da0, dp - dp0
                ph = phases[side][a:b]
                ok = np.isfinite(ph)
                if reconstruction == "deviation" and not np.any(dp):
                    new[a:b][ok] += np.radians(periodic_pchip(CONTROL_PHASES, da)(ph[ok]))
                    continue
                for s, e, wraps in _cycles([(a, b)], hs0[side], periodic):
                    idx = _cycle_index(s, e, wraps, segs0)
                    new[idx] = np.radians(synthesize_cycle(np.degrees(q[idx, j]), da, dp, reconstruction))
            if c in ("pelvis_tilt", "pelvis_list", "pelvis_rotation"):
                pelvis_change[c] = new - q[:, j]
            q[:, j] = new
        # torso keeps its world orientation: lumbar absorbs modelled pelvis changes
        for pel, lum in (("pelvis_tilt", "lumbar_extension"), ("pelvis_list", "lumbar_bending"),
                         ("pelvis_rotation", "lumbar_rotation")):
            if pel in pelvis_change and lum not in coords:
                q[:, layout.QPOS[lum]] -= pelvis_change[pel]
        segs, hs = segs0, hs0
        # step-width guard: the modelled hip adduction must not make the foot boxes touch
        q, abd = retarget.ensure_foot_clearance(q, segs0, 0.5 * retarget.FOOT_CLEARANCE)
        if not periodic:
            q, segs, hs = _restrict(q, keep, segs0, hs0)
        seg_speed = [v] * len(segs)
        if cadence == "no_slip":
            _, d0 = retarget.complete_root(q, segs, hs, seg_speed, dt, periodic)
            q, segs, hs = _retime(q, segs, hs, [ns / v for ns in d0["no_slip_speed"]])
        q, d = retarget.complete_root(q, segs, hs, seg_speed, dt, periodic)
        qvel = retarget.differentiate(q, segs, dt, periodic, travel=d["travel"])
        states[v] = np.concatenate([q[:, 2:], qvel], axis=1)
        seg_out[v], hs_out[v] = segs, hs
        diag[str(v)] = {"no_slip_speed_mean": float(np.mean(d["no_slip_speed"])),
                        "slip_factor_mean": float(np.mean(np.asarray(seg_speed) / np.asarray(d["no_slip_speed"]))),
                        "extra_abduction_deg_max": float(max(abd)), "n_states": len(q)}
    meta = {
        "format": FORMAT, "obs_layout": "speedpaper.layout.OBS_NAMES[:36]", "units": "rad, rad/s, m, m/s",
        "reference": {k: meta_ref.get(k) for k in ("source", "format", "level", "subjects", "speed_m_per_s",
                                                    "segment_speeds_m_per_s", "citation", "licence")},
        "coord_offsets_deg": meta_ref.get("coord_offsets_deg", {}), "periodic_segments": periodic,
        "model": {"coords": list(model.coords), "root_speed": model.root_speed, "order": model.order,
                  **{k: model.meta.get(k) for k in ("source", "fit_on", "groups", "group_speeds")}},
        "parameters": {"speeds": speeds, "anchor": anchor, "reconstruction": reconstruction, "cadence": cadence,
                       "base_speed": base_speed, "base_speeds_m_per_s": base_speeds,
                       "dt": dt, "coords": list(coords)},
        "diagnostics": diag, "versions": _versions(),
    }
    return ExpertData(states, seg_out, hs_out, meta)


def _cycle_index(s: int, e: int, wraps: bool, segments) -> np.ndarray:
    if not wraps:
        return np.arange(s, e)
    a, b = next((a, b) for a, b in segments if a <= s < b)
    return a + (np.arange(s, e) - a) % (b - a)


def _restrict(q, keep, segments, hs):
    """Keep frames where ``keep``; split segments accordingly and re-index heel strikes."""
    new_index = np.cumsum(keep) - 1
    segs = []
    for a, b in segments:
        idx = np.flatnonzero(keep[a:b]) + a
        if idx.size == 0:
            continue
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        segs += [(int(new_index[r[0]]), int(new_index[r[-1]]) + 1) for r in runs]
    out_hs = {s: [int(new_index[h]) for h in hs[s] if keep[h]] for s in hs}
    return q[keep], segs, out_hs


def _retime(q, segments, hs, factors):
    """Resample each periodic segment in time by ``factor`` (new length = round(len * factor))."""
    from scipy.interpolate import CubicSpline

    out_q, out_segs, out_hs = [], [], {"r": [], "l": []}
    start = 0
    for (a, b), f in zip(segments, factors):
        n_old = b - a
        n_new = max(4, int(round(n_old * f)))
        x_old = np.arange(n_old + 1) / n_old
        block = q[a:b]
        closed = np.concatenate([block, block[:1]])
        spl = CubicSpline(x_old, closed, axis=0, bc_type="periodic")
        out_q.append(spl(np.arange(n_new) / n_new))
        out_segs.append((start, start + n_new))
        for s in ("r", "l"):
            out_hs[s] += [start + int(round((h - a) * n_new / n_old)) % n_new for h in hs[s] if a <= h < b]
        start += n_new
    for s in out_hs:
        out_hs[s] = sorted(out_hs[s])
    return np.concatenate(out_q), out_segs, out_hs


def _versions() -> dict:
    import mujoco
    import scipy
    import statsmodels

    from . import __version__

    return {"speedpaper": __version__, "numpy": np.__version__, "scipy": scipy.__version__,
            "statsmodels": statsmodels.__version__, "mujoco": mujoco.__version__, "pandas": pd.__version__}


# ==========================================================================================================
# Defaults and cache
# ==========================================================================================================
_CODE_FILES = ("synth.py", "retarget.py", "gait_data.py", "reference.py", "data/fukuchi.py", "data/errors.py",
               "data/locomujoco.py", "assets/humanoid_torque.xml", "layout.py")


def _inputs_hash(params: dict, extra_files=()) -> str:
    pkg = Path(__file__).resolve().parent
    h = hashlib.sha256(json.dumps(_jsonable(params), sort_keys=True).encode())
    files = [pkg / f for f in _CODE_FILES] + [Path(p) for p in extra_files]
    for d in ("data/fukuchi2018", "data/fukuchi2018_subset"):
        files += sorted((pkg / d).glob("*.txt")) + sorted((pkg / d).glob("*.csv"))
    for f in files:
        if f.exists():
            h.update(f.name.encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:20]


def default_cache_dir() -> Path:
    return Path(os.environ.get("SPEEDPAPER_CACHE") or Path.home() / ".cache" / "speedpaper")


def load_gait_data(source="fukuchi") -> GaitCycles:
    """``"fukuchi"`` (embedded default), a Camargo data root (folder with ABxx), or a speedpaper gait CSV."""
    if isinstance(source, GaitCycles):
        return source
    if source in (None, "fukuchi"):
        from .data.fukuchi import load_fukuchi

        return load_fukuchi()
    p = Path(source)
    if p.is_dir():
        from .data.camargo import load_camargo

        return load_camargo(p)
    from .data.csvgait import load_gait_csv

    return load_gait_csv(p)


def load_reference(reference=None) -> ReferenceMotion:
    """None / ``"fukuchi"``: the default retargeted reference; a path: LocoMuJoCo ``.npz`` (keys q_*/dq_*) or a
    speedpaper reference ``.npz`` (with segments and heel strikes in its meta)."""
    from . import retarget

    if isinstance(reference, ReferenceMotion):
        return reference
    if reference in (None, "fukuchi"):
        return retarget.default_reference()
    p = Path(reference)
    with np.load(p, allow_pickle=False) as z:
        is_loco = any(k.startswith("q_") for k in z.files)
    return retarget.locomujoco_reference(p) if is_loco else ReferenceMotion.load(p)


def model_coords(which: str | tuple = "all") -> tuple[str, ...] | None:
    """``"all"``: every coordinate the data provide (as the original, which modelled every coordinate);
    ``"sagittal"``: hip flexion, knee and ankle of both legs (the joints the paper names)."""
    if which == "all":
        return None
    if which == "sagittal":
        return SAGITTAL_COORDS
    return tuple(which)


def default_expert_data(cache_dir=None, *, speeds=PAPER_SPEEDS, order: int = 1, coords="all", data="fukuchi",
                        reference=None, root_speed: float = ROOT_SPEED, anchor: str = "model",
                        reconstruction: str = "deviation", cadence: str = "reference",
                        use_cache: bool = True) -> ExpertData:
    """13-speed expert data from the embedded default: Fukuchi reference + Fukuchi multi-speed model.

    Deterministic. Cached as ``<cache_dir>/expert_<hash>.npz`` (default ``$SPEEDPAPER_CACHE`` or
    ``~/.cache/speedpaper``), keyed by a hash of the parameters, the data files and this code; an unwritable
    cache is skipped silently. ``reference``: None (Fukuchi), or a path to LocoMuJoCo's real walking ``.npz``.
    """
    params = {"speeds": sorted(round(float(v), 2) for v in speeds), "order": order, "coords": coords,
              "data": str(data), "reference": str(reference), "root_speed": root_speed, "anchor": anchor,
              "reconstruction": reconstruction, "cadence": cadence, "format": FORMAT}
    extra = [p for p in (data, reference) if isinstance(p, (str, os.PathLike)) and Path(p).is_file()]
    path = None
    if use_cache:
        path = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        path = path / f"expert_{_inputs_hash(params, extra)}.npz"
        if path.exists():
            try:
                return ExpertData.load(path)
            except ValueError:
                pass
    cycles = load_gait_data(data)
    model = fit_speed_model(cycles, coords=model_coords(coords), root_speed=root_speed, order=order)
    ref = load_reference(reference)
    expert = synthesize(ref, model, params["speeds"], anchor=anchor, reconstruction=reconstruction, cadence=cadence)
    expert.meta["data"] = {k: cycles.meta.get(k) for k in ("source", "citation", "licence", "dropped_subjects")}
    expert.meta["cache_key"] = path.stem if path else None
    if path is not None:
        try:
            expert.save(path)
        except OSError:
            pass
    return expert


# ==========================================================================================================
# Ground-truth cycles of the expert data (for the evaluation)
# ==========================================================================================================
def expert_reference_cycles(expert: ExpertData, side: str = "l", joints=EVAL_JOINTS, n_points: int = N_PHASE,
                            convention: str = "model", mean: bool = False) -> dict:
    """Synthetic ground-truth joint-angle cycles (deg) per speed: ``{speed: {joint: (n_cycles, n_points)}}``.

    Cycles run from heel strike to heel strike of ``side`` (default the LEFT leg, as the paper's evaluation
    compares the agent's left-leg cycles), resampled to ``n_points`` phases 0..100 %. ``convention="model"``:
    model coordinates (knee flexion negative; what the agent produces); ``"dataset"``: the per-subject
    retargeting offsets removed (the multi-speed data set's values). ``mean=True`` returns the mean cycle.
    """
    from .gait_data import resample_cycle

    if side not in ("r", "l"):
        raise ValueError(f"side={side!r}: expected 'r' or 'l'")
    if convention not in ("model", "dataset"):
        raise ValueError(f"convention={convention!r}: expected 'model' or 'dataset'")
    periodic = bool(expert.meta.get("periodic_segments", True))
    offsets = expert.meta.get("coord_offsets_deg", {})
    out = {}
    for v in expert.speeds:
        st = expert.states(v)
        segs = [tuple(int(x) for x in s) for s in expert.segments(v)]
        cyc = _cycles(segs, expert.heel_strikes(v, side), periodic)
        res = {}
        for jn in joints:
            coord = f"{jn}_{side}" if f"q_{jn}_{side}" in layout.OBS else jn
            y = np.degrees(st[:, layout.OBS[f"q_{coord}"]].astype(np.float64))
            rows = []
            for s, e, wraps in cyc:
                k, (a, b) = next((k, ab) for k, ab in enumerate(segs) if ab[0] <= s < ab[1])
                idx = np.append(_cycle_index(s, e, wraps, segs), a + (e - a) % (b - a))
                c = resample_cycle(y[idx], 0, len(idx) - 1, n_points)
                if convention == "dataset" and coord in offsets:
                    c = c - offsets[coord][k % len(offsets[coord])]
                rows.append(c)
            arr = np.array(rows).reshape(-1, n_points)
            res[jn] = arr.mean(axis=0) if mean else arr
        out[v] = res
    return out


def expert_stride_times(expert: ExpertData, side: str = "l", control_dt: float = 0.01) -> dict:
    """Mean stride duration (s) per speed of the expert data, heel strike to heel strike of ``side``:
    ``{speed: s}``. The states are sampled at the control rate (``control_dt`` s, 100 Hz)."""
    if side not in ("r", "l"):
        raise ValueError(f"side={side!r}: expected 'r' or 'l'")
    periodic = bool(expert.meta.get("periodic_segments", True))
    out = {}
    for v in expert.speeds:
        segs = [tuple(int(x) for x in s) for s in expert.segments(v)]
        cyc = _cycles(segs, expert.heel_strikes(v, side), periodic)
        out[v] = float(np.mean([e - s for s, e, _ in cyc]) * control_dt) if cyc else float("nan")
    return out


def ground_truth_cycles(speeds=PAPER_SPEEDS, expert: ExpertData | None = None, side: str = "l",
                        segmentation: str = "hip_minima", n_points: int = N_PHASE) -> dict:
    """The evaluation's ground truth: ``{speed: {joint: (n_points,) deg}}``, the synthetic expert data's mean
    LEFT-leg cycle (default) in the biomechanics convention (flexion / dorsiflexion positive,
    :func:`speedpaper.metrics.to_biomech_convention`), as :mod:`speedpaper.evaluate` measures the agent.

    ``segmentation="hip_minima"`` (default) cuts cycles at local minima of hip flexion with
    :func:`speedpaper.metrics.segment_cycles`, exactly as the agent's cycles are cut (the paper cut both at hip
    minima, with a degree/radian quirk in the ground truth's threshold that this avoids); ``"heel_strike"``
    uses the expert data's heel strikes. ``expert`` defaults to :func:`default_expert_data`.
    """
    from . import metrics

    expert = expert if expert is not None else default_expert_data(speeds=speeds)
    wanted = [round(float(v), 2) for v in speeds]
    if segmentation == "heel_strike":
        hs = expert_reference_cycles(expert, side=side, mean=True)
        return {v: {j: np.degrees(metrics.to_biomech_convention(j, np.radians(hs[v][j]))) for j in EVAL_JOINTS}
                for v in wanted}
    if segmentation != "hip_minima":
        raise ValueError(f"segmentation={segmentation!r}: expected 'hip_minima' or 'heel_strike'")
    periodic = bool(expert.meta.get("periodic_segments", True))
    out = {}
    for v in wanted:
        st = expert.states(v).astype(np.float64)
        ang = {j: np.degrees(metrics.to_biomech_convention(j, st[:, layout.OBS[f"q_{j}_{side}"]]))
               for j in EVAL_JOINTS}
        rows = {j: [] for j in EVAL_JOINTS}
        for a, b in expert.segments(v):
            reps = 3 if periodic else 1
            seg = {j: np.tile(ang[j][a:b], reps) for j in EVAL_JOINTS}
            n = b - a
            for s, e in metrics.segment_cycles(seg["hip_flexion"], min_length=max(2, min(60, n // 2))):
                if periodic and not (n <= s < 2 * n):
                    continue          # one copy of each cycle (the middle tile)
                for j in EVAL_JOINTS:
                    rows[j].append(metrics.resample_cycles(seg[j], [(s, e)], n_points)[0])
        if not rows["hip_flexion"]:
            raise ValueError(f"no gait cycle found in the expert data at {v} m/s")
        out[v] = {j: np.mean(rows[j], axis=0) for j in EVAL_JOINTS}
    return out


# ==========================================================================================================
# Quality of the synthetic data
# ==========================================================================================================
def rmse_r2(pred: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    pred, truth = np.asarray(pred, float), np.asarray(truth, float)
    err = pred - truth
    rmse = float(np.sqrt(np.mean(err ** 2)))
    ss_tot = float(np.sum((truth - truth.mean()) ** 2))
    return rmse, (float(1.0 - np.sum(err ** 2) / ss_tot) if ss_tot > 0 else float("nan"))


def _eval_coords(side: str) -> tuple[str, ...]:
    return tuple(f"{j}_{side}" for j in EVAL_JOINTS)


def fit_quality(cycles: GaitCycles, order: int = 1, root_speed: float = ROOT_SPEED, side: str = "r",
                base_group: str | None = None, model: SpeedModel | None = None) -> pd.DataFrame:
    """Fit error of the speed model itself: base = the subject-average cycle at the group nearest the root
    speed, synthetic curves at every group's speed vs that group's average. One row per (joint, group)."""
    avg = cycles.average_by_speed()
    coords = _eval_coords(side)
    model = model or fit_speed_model(avg, coords=coords, root_speed=root_speed, order=order)
    g0 = avg.groups.index(base_group) if base_group else avg.group_index(root_speed)
    rows = []
    for c in coords:
        base = avg.coord(c)[g0]
        for g, v in zip(avg.groups, avg.speeds):
            syn = synthesize_curve(base, model, c, v)
            rmse, r2 = rmse_r2(syn, avg.coord(c)[avg.groups.index(g)])
            rows.append({"evaluation": "fit", "joint": joint_family(c), "group": g, "speed": float(v),
                         "rmse_deg": rmse, "r2": r2, "order": order})
    return pd.DataFrame(rows)


def loso_quality(cycles: GaitCycles, order: int = 1, root_speed: float = ROOT_SPEED, side: str = "r",
                 base_group: str | None = None, subjects=None) -> pd.DataFrame:
    """The paper's sense: synthetic data built from ONE subject's cycle near the root speed (speed model fitted on
    the other subjects), compared with the other subjects' average at each speed; leave-one-subject-out.
    One row per (held-out subject, joint, group)."""
    coords = _eval_coords(side)
    groups = dict(cycles.speed_groups())
    if base_group is None:
        base_group = min(groups, key=lambda g: abs(groups[g] - root_speed))
    rows = []
    for s in (subjects or cycles.subjects):
        others = cycles.select(exclude_subjects=[s])
        mine = cycles.select(subjects=[s], groups=[base_group])
        if len(mine.trials) != 1:
            continue
        avg = others.average_by_speed()
        model = fit_speed_model(avg, coords=coords, root_speed=root_speed, order=order)
        for c in coords:
            base = mine.coord(c)[0]
            for g, v in zip(avg.groups, avg.speeds):
                syn = synthesize_curve(base, model, c, v)
                rmse, r2 = rmse_r2(syn, avg.coord(c)[avg.groups.index(g)])
                rows.append({"evaluation": "loso", "subject": s, "joint": joint_family(c), "group": g,
                             "speed": float(v), "rmse_deg": rmse, "r2": r2, "order": order})
    return pd.DataFrame(rows)


def leave_one_speed_out(cycles: GaitCycles, orders=(1, 2), root_speed: float = ROOT_SPEED, side: str = "r") -> pd.DataFrame:
    """Linear vs nonlinear speed model: each speed group (except the base group) is held out, the model is fitted
    on the rest, and the base-group average transformed to the held-out speed is compared with that group's
    average. One row per (order, joint, held-out group)."""
    coords = _eval_coords(side)
    avg = cycles.average_by_speed()
    g0 = avg.group_index(root_speed)
    rows = []
    for order in orders:
        for gi, (g, v) in enumerate(zip(avg.groups, avg.speeds)):
            if gi == g0:
                continue
            keep = [i for i in range(len(avg.groups)) if i != gi]
            sub = SpeedCurves(avg.speeds[keep], tuple(avg.groups[i] for i in keep), avg.coords, avg.curves[keep],
                              avg.n_subjects[keep], tuple(avg.subjects[i] for i in keep))
            model = fit_speed_model(sub, coords=coords, root_speed=root_speed, order=order)
            for c in coords:
                syn = synthesize_curve(avg.coord(c)[g0], model, c, v)
                rmse, r2 = rmse_r2(syn, avg.coord(c)[gi])
                rows.append({"evaluation": "leave_one_speed_out", "order": order, "joint": joint_family(c),
                             "group": g, "speed": float(v), "rmse_deg": rmse, "r2": r2})
    return pd.DataFrame(rows)


def evaluate_quality(cycles: GaitCycles, order: int = 1, orders=(1, 2), root_speed: float = ROOT_SPEED,
                     side: str = "r") -> dict:
    """All quality tables: ``loso`` (paper sense), ``fit`` (model fit error), ``loso_speed`` (linear vs
    quadratic) and ``summary`` (with the paper's numbers)."""
    loso = loso_quality(cycles, order=order, root_speed=root_speed, side=side)
    fit = fit_quality(cycles, order=order, root_speed=root_speed, side=side)
    los = leave_one_speed_out(cycles, orders=orders, root_speed=root_speed, side=side)
    return {"loso": loso, "fit": fit, "loso_speed": los, "summary": quality_summary(loso, fit, los)}


def quality_summary(loso: pd.DataFrame, fit: pd.DataFrame, loso_speed: pd.DataFrame | None = None,
                    speed_range=(layout.SPEED_MIN - 0.1, layout.SPEED_MAX + 0.1)) -> pd.DataFrame:
    """The RMSE / R^2 table next to the paper's numbers.

    Speeds within ``speed_range`` (default 0.55-1.95 m/s, around the paper's 0.65-1.85; for Fukuchi this drops
    the 0.49 m/s level) are averaged. LOSO: per subject the mean over joints and speeds, then mean +- SD over
    subjects (and, in a second row, mean +- SD over speeds); fit: mean +- SD over speeds. The paper does not say
    over what its +- 0.16 deg is taken.
    """
    def in_range(df):
        return df[(df["speed"] >= speed_range[0]) & (df["speed"] <= speed_range[1])]

    rows = [{"evaluation": "paper (Camargo, LocoMuJoCo base, 22-subject mean)", "rmse_deg_mean": PAPER_QUALITY["rmse_deg_mean"],
             "rmse_deg_sd": PAPER_QUALITY["rmse_deg_sd"], "r2_mean": PAPER_QUALITY["r2"], "r2_sd": float("nan"),
             "n": float("nan")}]
    lo = in_range(loso)
    per_subject = lo.groupby("subject")[["rmse_deg", "r2"]].mean()
    rows.append({"evaluation": "ours: single-subject base vs other subjects' mean (LOSO)",
                 "rmse_deg_mean": per_subject["rmse_deg"].mean(), "rmse_deg_sd": per_subject["rmse_deg"].std(ddof=1),
                 "r2_mean": per_subject["r2"].mean(), "r2_sd": per_subject["r2"].std(ddof=1), "n": len(per_subject)})
    per_group = lo.groupby("group")[["rmse_deg", "r2"]].mean()
    rows.append({"evaluation": "  same, SD over speeds (mean over subjects and joints per speed)",
                 "rmse_deg_mean": per_group["rmse_deg"].mean(), "rmse_deg_sd": per_group["rmse_deg"].std(ddof=1),
                 "r2_mean": per_group["r2"].mean(), "r2_sd": per_group["r2"].std(ddof=1), "n": len(per_group)})
    for joint, d in lo.groupby("joint", sort=False):
        ps = d.groupby("subject")[["rmse_deg", "r2"]].mean()
        rows.append({"evaluation": f"  LOSO {joint}", "rmse_deg_mean": ps["rmse_deg"].mean(),
                     "rmse_deg_sd": ps["rmse_deg"].std(ddof=1), "r2_mean": ps["r2"].mean(),
                     "r2_sd": ps["r2"].std(ddof=1), "n": len(ps)})
    fi = in_range(fit)
    per_speed = fi.groupby("group")[["rmse_deg", "r2"]].mean()
    rows.append({"evaluation": "ours: linear-model fit error (base = average curve)",
                 "rmse_deg_mean": per_speed["rmse_deg"].mean(), "rmse_deg_sd": per_speed["rmse_deg"].std(ddof=1),
                 "r2_mean": per_speed["r2"].mean(), "r2_sd": per_speed["r2"].std(ddof=1), "n": len(per_speed)})
    if loso_speed is not None and len(loso_speed):
        for order, d in loso_speed.groupby("order"):
            pg = d.groupby("group")[["rmse_deg", "r2"]].mean()
            rows.append({"evaluation": f"ours: leave-one-speed-out, order {order} ({'linear' if order == 1 else 'quadratic'})",
                         "rmse_deg_mean": pg["rmse_deg"].mean(), "rmse_deg_sd": pg["rmse_deg"].std(ddof=1),
                         "r2_mean": pg["r2"].mean(), "r2_sd": pg["r2"].std(ddof=1), "n": len(pg)})
    return pd.DataFrame(rows)
