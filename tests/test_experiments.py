"""speedpaper.experiments: Table I exclusion rule, percent-change direction, evaluation cache, chirp shapes,
kinetics conventions (fast; one tiny smoke agent per session)."""
import numpy as np
import pandas as pd
import pytest

from speedpaper import experiments as ex
from speedpaper import layout, results
from speedpaper.evaluate import EVAL_JOINTS, Evaluation

SPEEDS = (0.85, 1.25, 1.65)


def fake_evaluation(speed_rmse, speed_r2, joint_rmse=None, joint_r2=None, trials=3, strides=True, seed=0):
    """An Evaluation shaped like evaluate_policy's, with given per-trial means (small trial-to-trial noise)."""
    rng = np.random.default_rng(seed)
    rows, trows = [], []
    for t in range(trials):
        jr = None if joint_rmse is None else joint_rmse + 0.05 * rng.standard_normal()
        jq = None if joint_r2 is None else joint_r2 + 0.005 * rng.standard_normal()
        for v in SPEEDS:
            row = {"trial": t, "target_speed": v, "measured_speed": v + 0.01 * rng.standard_normal(),
                   "fall_rate": 0.0, "mean_length": 150.0, "n_cycles": 2 if strides else 0}
            if strides:
                row.update({f"rmse_{j}": jr * (0.8 + 0.2 * k) for k, j in enumerate(EVAL_JOINTS)})
                row.update({f"r2_{j}": jq for j in EVAL_JOINTS})
                row.update(joint_rmse=float(np.mean([jr * (0.8 + 0.2 * k) for k in range(3)])), joint_r2=jq)
            rows.append(row)
        trows.append({"trial": t, "speed_rmse": speed_rmse + 0.002 * rng.standard_normal(),
                      "speed_r2": speed_r2 + 0.002 * rng.standard_normal(),
                      "joint_rmse": float(np.mean([r["joint_rmse"] for r in rows if r["trial"] == t]))
                      if strides else np.nan,
                      "joint_r2": jq if strides else np.nan, "fall_rate": 0.0, "speeds_walking": 3,
                      "speeds_with_cycles": 3 if strides else 0})
    return Evaluation(pd.DataFrame(rows), pd.DataFrame(trows), {})


# -- Table I ------------------------------------------------------------------------------------------------
def test_reward_table_exclusion_rule_and_best():
    evs = {
        0.0: fake_evaluation(0.50, -0.8, 5.4, 0.80, seed=1),
        0.1: fake_evaluation(0.19, 0.73, 3.9, 0.90, seed=2),       # best joint angles
        0.4: fake_evaluation(0.03, 0.99, strides=False, seed=3),   # best speed, but no valid stride: excluded
        0.5: fake_evaluation(0.06, 0.98, 5.2, 0.83, seed=4),       # best speed among the included
        0.7: None,                                                 # not trained
    }
    t = ex.reward_table(evs)
    v = t.values.set_index("speed_ratio")
    assert v.loc[0.4, "status"].startswith("excluded")
    assert v.loc[0.7, "status"] == "not trained"
    assert np.isnan(v.loc[0.4, "joint_rmse_mean"]) and np.isfinite(v.loc[0.4, "speed_rmse_mean"])
    assert v["best_joint_rmse"].tolist() == [False, True, False, False, False]
    assert v["best_joint_r2"].idxmax() == 0.1
    assert v["best_speed_rmse"].idxmax() == 0.5 and not v.loc[0.4, "best_speed_rmse"]
    assert v["best_speed_r2"].idxmax() == 0.5
    d = t.display.set_index("Speed")
    assert d.loc["0.4", "Joint-angle RMSE (deg)"] == "–" and d.loc["0.4", "Joint-angle R²"] == "–"
    assert "±" in d.loc["0.4", "Speed RMSE (m/s)"] and not d.loc["0.4", "Speed RMSE (m/s)"].startswith("**")
    assert d.loc["0.1", "Joint-angle RMSE (deg)"].startswith("**")
    assert d.loc["0.5", "Speed RMSE (m/s)"].startswith("**")
    assert d.loc["0.7", "Speed RMSE (m/s)"] == "not trained"
    assert r"\textbf{" in t.latex and "--" in t.latex and t.latex.count(r"\hline") == 3 + len(evs)
    assert v.loc[0.4, "paper_joint_rmse"] == "–" and v.loc[0.1, "paper_joint_rmse"] == "3.86 ± 0.07"
    assert "Training (M steps)" not in t.display
    b = ex.reward_table(evs, budgets={0.0: 14_000_000, 0.5: 20_000_000, 0.7: 5})
    bd = b.display.set_index("Speed")["Training (M steps)"]
    assert bd["0"] == "14" and bd["0.5"] == "20" and bd["0.1"] == "" and bd["0.7"] == ""
    assert b.values.set_index("speed_ratio").loc[0.0, "env_steps"] == 14_000_000


def test_reward_table_partial_strides_is_included():
    ev = fake_evaluation(0.1, 0.9, 5.0, 0.8, trials=3)
    ps = ev.per_speed
    gone = ps["trial"] == 2
    ps.loc[gone, "n_cycles"] = 0
    ps.loc[gone, ["joint_rmse", "joint_r2"]] = np.nan
    ev.per_trial.loc[2, ["joint_rmse", "joint_r2"]] = np.nan
    v = ex.reward_table({0.3: ev}).values.iloc[0]
    assert v["status"] == "ok" and v["trials_with_strides"] == 2 and np.isfinite(v["joint_rmse_mean"])


# -- percent change and paired tests -------------------------------------------------------------------------
def test_curriculum_percent_change_direction():
    prog = fake_evaluation(0.06, 0.98, 3.0, 0.90, trials=5, seed=5)
    rand = fake_evaluation(0.10, 0.93, 5.0, 0.60, trials=5, seed=6)
    c = ex.curriculum_comparison(prog, rand).set_index("metric")
    assert c.loc["joint_rmse", "change_pct_mean"] == pytest.approx(-40.0, abs=3.0)   # lower with progressive
    assert c.loc["joint_r2", "change_pct_mean"] == pytest.approx(50.0, abs=3.0)      # higher with progressive
    assert c.loc["speed_rmse", "change_pct_mean"] < 0 < c.loc["speed_r2", "change_pct_mean"]
    assert (c["n_pairs"] == 5).all() and c.loc["joint_rmse", "significant"] and c.loc["joint_rmse", "p"] < 0.05
    assert c.loc["joint_rmse", "paper_change_pct_mean"] == -41.48
    # per trial: change = 100 (new - old) / |old|
    a = prog.per_trial["speed_r2"].to_numpy()
    b = rand.per_trial["speed_r2"].to_numpy()
    assert c.loc["speed_r2", "change_pct_mean"] == pytest.approx(np.mean(100 * (a - b) / np.abs(b)))
    # swapped roles flip the sign
    assert ex.curriculum_comparison(rand, prog).set_index("metric").loc["joint_rmse", "change_pct_mean"] > 0


def test_comparison_handles_missing_and_strideless_agents():
    prog = fake_evaluation(0.06, 0.98, 3.0, 0.90)
    c = ex.curriculum_comparison(prog, None).set_index("metric")
    assert np.isfinite(c.loc["joint_rmse", "progressive_mean"]) and np.isnan(c.loc["joint_rmse", "change_pct_mean"])
    c = ex.curriculum_comparison(prog, fake_evaluation(0.1, 0.9, strides=False)).set_index("metric")
    assert c.loc["joint_rmse", "n_pairs"] == 0 and c.loc["speed_rmse", "n_pairs"] == 3
    cmp = ex.baseline_vs_optimal(prog, fake_evaluation(0.24, 0.59, 6.5, 0.70, seed=9))
    t = cmp.tests.set_index("metric")
    assert t.loc["speed_rmse", "stars"] == "*" and t.loc["rmse_knee_angle", "n_pairs"] == 3
    assert set(cmp.per_joint["joint"]) == set(EVAL_JOINTS) and len(cmp.per_speed) == 2 * len(SPEEDS)


# -- evaluation cache ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tiny_agent():
    return results.get_agent("optimal", "smoke", progress=False)


def test_df_json_roundtrip_is_exact():
    df = pd.DataFrame({"a": [1, 2], "b": [0.1 + 0.2, np.nan], "c": ["x", "y"], "d": [True, False]})
    back = ex.df_from_json(__import__("json").loads(__import__("json").dumps(ex.df_to_json(df))))
    pd.testing.assert_frame_equal(df, back)


def test_evaluation_cache_identical_and_invalidated(tiny_agent, tmp_path, monkeypatch):
    calls = []
    real = ex.evaluate_policy

    def counting(*a, **k):
        calls.append(k["horizon"])
        return real(*a, **k)

    monkeypatch.setattr(ex, "evaluate_policy", counting)
    kw = dict(speeds=(1.05, 1.45), trials=2, episodes=1, horizon=30)
    first = ex.evaluate_agent(tiny_agent, "smoke", "tiny", cache_dir=tmp_path, **kw)
    again = ex.evaluate_agent(tiny_agent, "smoke", "tiny", cache_dir=tmp_path, **kw)
    assert calls == [30]
    pd.testing.assert_frame_equal(first.per_speed, again.per_speed)
    pd.testing.assert_frame_equal(first.per_trial, again.per_trial)
    assert (tmp_path / "smoke" / "tiny.json").exists() and (tmp_path / "smoke" / "tiny.csv").exists()
    ex.evaluate_agent(tiny_agent, "smoke", "tiny", cache_dir=tmp_path, **{**kw, "horizon": 31})
    assert calls == [30, 31]                           # settings changed -> re-evaluated
    ex.evaluate_agent(tiny_agent, "smoke", "tiny", cache_dir=tmp_path, **{**kw, "horizon": 31})
    assert calls == [30, 31]
    # different weights -> different key
    import copy

    import torch

    other = copy.deepcopy(tiny_agent)
    with torch.no_grad():
        next(other.policy.parameters()).add_(0.01)
    assert ex.agent_sha(other) != ex.agent_sha(tiny_agent)
    ex.evaluate_agent(other, "smoke", "tiny", cache_dir=tmp_path, **kw)
    assert calls == [30, 31, 30]


def test_chirp_tracking_shapes(tiny_agent):
    c = ex.chirp_tracking(tiny_agent.policy, duration=0.4, episodes=2, seed=1)
    T = 40
    assert c.time.shape == c.target.shape == c.mean.shape == c.sd.shape == c.n_alive.shape == (T,)
    assert c.measured.shape == c.smoothed.shape == (T, 2)
    assert c.lengths.shape == c.fell.shape == c.rmse.shape == (2,)
    assert c.target[0] == pytest.approx(1.25) and np.all((c.target >= 0.65) & (c.target <= 1.85))
    for i, L in enumerate(c.lengths):
        assert np.isfinite(c.smoothed[:L, i]).all() and np.isnan(c.smoothed[L:, i]).all()
    s = c.summary()
    assert s["episodes"] == 2 and s["falls"] + s["completed"] <= 2


def test_moving_average_centred():
    x = np.arange(10.0)
    np.testing.assert_allclose(ex.moving_average(x, 3)[1:-1], x[1:-1])
    assert ex.moving_average(x, 3)[0] == pytest.approx(0.5)


# -- kinetics ------------------------------------------------------------------------------------------------
def test_episode_kinetics_signs_and_cycles():
    from speedpaper.retarget import default_reference

    ref = default_reference()
    a, b = ref.meta["segments"][0]
    q = np.tile(ref.qpos[a:b], (3, 1))            # periodic segment, 3 loops
    q[:, [layout.QPOS["pelvis_tx"], layout.QPOS["pelvis_tz"]]] = 0.0
    n = b - a
    hs = ex.episode_gait_cycles(q, "l", "heel_strike")
    assert len(hs) >= 2 and all(abs((e - s) - n // 2) <= 2 for s, e in hs)   # 2 cycles per segment
    hm = ex.episode_gait_cycles(q, "l", "hip_minima")
    assert len(hm) >= 2
    T = len(q)
    actions = np.zeros((T, layout.ACTION_DIM))
    actions[:, layout.ACT["hip_flexion_l"]] = 0.5        # a flexing hip torque
    actions[:, layout.ACT["ankle_angle_l"]] = -0.5       # a plantarflexing ankle torque
    qvel = np.zeros((T, layout.NV))
    qvel[:, layout.QPOS["hip_flexion_l"]] = 1.0          # hip flexing at 1 rad/s
    k = ex.episode_kinetics(q, qvel, actions, "l")
    g = dict(zip(layout.ACTUATED_JOINTS, layout.GEARS))
    assert k["moment"]["hip_flexion"][0] == pytest.approx(-0.5 * g["hip_flexion_l"] / layout.BODY_MASS_KG)
    assert k["moment"]["ankle_angle"][0] > 0             # plantarflexor moment positive
    assert k["power"]["hip_flexion"][0] > 0              # torque along motion = generation
    assert k["angle"]["knee_angle"].max() > 30           # knee flexion positive in degrees


def test_dataset_kinetics_conventions():
    curves, trials = ex.dataset_kinetics(subjects=[12])
    assert set(curves["quantity"]) == set(ex.QUANTITIES) and trials["stride_time_s"].gt(0).all()
    t = trials.sort_values("speed")
    assert t["stride_time_s"].iloc[0] > t["stride_time_s"].iloc[-1]          # faster -> shorter strides
    d = curves[curves["group"] == "T05"].set_index(["quantity", "joint", "phase"])["mean"].sort_index()
    ankle = d.loc[("moment", "ankle_angle")]
    assert ankle.max() > 0.5 and 35 <= ankle.idxmax() <= 60                  # plantarflexor peak in late stance
    hip = d.loc[("moment", "hip_flexion")]
    assert hip.loc[0:12].mean() > 0 > hip.loc[40:55].mean()                  # extensor early, flexor late
    assert d.loc[("power", "ankle_angle")].max() > 0.5                       # push-off generation


# -- agents in the paper profile -----------------------------------------------------------------------------
def test_available_agent_never_trains_in_paper(monkeypatch):
    from speedpaper import pretrained

    monkeypatch.setattr(pretrained, "available", lambda: [])
    monkeypatch.setattr(results, "get_agent", lambda *a, **k: pytest.fail("must not train"))
    said = []
    assert results.available_agent("random", "paper", notice=said.append) is None
    assert "make paper RETRAIN=1" in said[0] and "'random'" in said[0]
    assert results.canonical_agent("ratio_0.5") == "optimal" and results.canonical_agent("ratio_0.8") == "ratio_0.8"


# -- gait shape ---------------------------------------------------------------------------------------------
def test_gait_shape_puts_the_agent_beside_the_expert_data():
    ev = fake_evaluation(0.1, 0.9, 10.0, 0.5)
    ev.per_speed["stride_time_s"] = 0.8
    for k, j in enumerate(EVAL_JOINTS):
        ev.per_speed[f"rom_{j}"] = 10.0 * (k + 1)
    table = ex.gait_shape({"optimal": ev, "baseline": None})
    assert list(table["agent"].unique()) == ["optimal"] and list(table["target_speed"]) == list(SPEEDS)
    np.testing.assert_allclose(table["stride_time_s"], 0.8)
    np.testing.assert_allclose(table["rom_knee_angle"], 20.0)
    gt = ex.ground_truth(SPEEDS)
    np.testing.assert_allclose(table["truth_rom_hip_flexion"], [np.ptp(gt[v]["hip_flexion"]) for v in SPEEDS])
    assert (table["truth_rom_knee_angle"] > 40).all()          # a walking knee flexes by more than 40 deg
    assert table["truth_stride_time_s"].between(0.8, 1.5).all()
    assert ex.gait_shape({"baseline": None}).empty


def test_cycle_statistics_durations_and_kept_fraction():
    st = ex.cycle_statistics([100, 110], [50, 100, 110, 40], control_dt=0.01)
    assert st["n_cycles_all"] == 4 and st["kept_fraction"] == pytest.approx(0.5)
    assert st["stride_s"] == pytest.approx(1.05) and st["stride_all_s"] == pytest.approx(0.75)
    d = np.array([0.5, 1.0, 1.1, 0.4])
    assert st["stride_cv_all"] == pytest.approx(d.std(ddof=1) / d.mean())
    empty = ex.cycle_statistics([], [], control_dt=0.01)
    assert empty["n_cycles_all"] == 0 and np.isnan(empty["kept_fraction"]) and np.isnan(empty["stride_s"])


def test_hip_minimum_cycles_keep_the_hip_range_of_a_quick_gait():
    """A 0.7 s hip oscillation whose heel strikes come every one to three cycles (session 5's single-stage agent):
    cycles cut at irregular events average to a flat curve; cut at hip minima they keep the hip's range."""
    t = np.arange(3000) * 0.01
    hip = 20.0 * np.sin(2 * np.pi * t / 0.7)                    # deg
    cycles = ex.episode_gait_cycles(_hip_only_qpos(hip), "l", "hip_minima", min_stride=60)
    assert len(cycles) > 30 and all(abs((b - a) - 70) <= 1 for a, b in cycles)
    mean = np.mean([np.interp(np.linspace(a, b, 101), np.arange(len(hip)), hip) for a, b in cycles], axis=0)
    assert np.ptp(mean) > 35
    rng = np.random.default_rng(0)
    events = np.cumsum(rng.integers(60, 210, size=20))          # irregular "heel strikes", 0.6-2.1 s apart
    irregular = [(a, b) for a, b in zip(events[:-1], events[1:]) if b < len(hip)]
    flat = np.mean([np.interp(np.linspace(a, b, 101), np.arange(len(hip)), hip) for a, b in irregular], axis=0)
    assert np.ptp(flat) < 0.5 * np.ptp(mean)


def _hip_only_qpos(hip_deg):
    from speedpaper.retarget import default_reference

    q = np.tile(default_reference().qpos[:1], (len(hip_deg), 1))
    q[:, layout.QPOS["hip_flexion_l"]] = np.radians(hip_deg)
    return q


def test_agent_cycle_table_one_row_per_speed():
    rows = []
    for v in (0.65, 1.25):
        rows += ex._long_rows(v, {q: {j: np.zeros((2, ex.N_POINTS)) for j in EVAL_JOINTS} for q in ex.QUANTITIES}, 2,
                              ex.cycle_statistics([70, 72], [50, 70, 72], 0.01))
    tab = ex.agent_cycle_table(pd.DataFrame(rows))
    assert tab["speed"].tolist() == [0.65, 1.25]
    assert tab["kept_fraction"].tolist() == pytest.approx([2 / 3, 2 / 3])
