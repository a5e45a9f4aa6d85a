"""Evaluation helpers that describe the gait's shape: stride time and range of motion."""
import numpy as np
import pandas as pd
import pytest

from speedpaper import layout
from speedpaper.evaluate import (ALL_STRIDES_MIN_LENGTH, Evaluation, Rollouts, episode_strides, gait_shape_table,
                                 mean_cycle, range_of_motion, stride_times)
from speedpaper.synth import ExpertData, expert_stride_times


def _rollouts(period: int, length: int, amplitude_deg: float = 20.0, n: int = 2) -> Rollouts:
    """``n`` episodes whose left hip flexes as a sinusoid of ``period`` control steps (knee, ankle smaller)."""
    T = 1000
    t = np.arange(T)
    qpos = np.zeros((T, n, layout.NQ))
    qpos[:, :, layout.QPOS["hip_flexion_l"]] = np.radians(amplitude_deg * np.sin(2 * np.pi * t / period))[:, None]
    qpos[:, :, layout.QPOS["knee_angle_l"]] = np.radians(-30 * (1 + np.sin(2 * np.pi * t / period)))[:, None]
    qpos[:, :, layout.QPOS["ankle_angle_l"]] = np.radians(5 * np.cos(2 * np.pi * t / period))[:, None]
    z = np.zeros((T, n))
    return Rollouts(qpos=qpos, qvel=np.zeros((T, n, layout.NV)), actions=np.zeros((T, n, layout.ACTION_DIM)),
                    speed=z, alive=np.ones((T, n), bool), lengths=np.full(n, length), fell=np.zeros(n, bool),
                    targets=z + 1.25)


def test_stride_times_and_range_of_motion_of_a_known_gait():
    ro = _rollouts(period=100, length=1000)   # minima on samples 75, 175, ...

    strides = episode_strides(ro, 0)
    assert len(strides) >= 7 and all(e - s == 100 for s, e in strides)
    durations = stride_times(ro, range(2), control_dt=0.01)
    assert len(durations) == 2 * len(strides)
    np.testing.assert_allclose(durations, 1.00)
    cycle, n = mean_cycle(ro, range(2))
    rom = range_of_motion(cycle)
    assert n == len(durations)
    assert rom["hip_flexion"] == pytest.approx(40.0, abs=0.5)     # 2 x 20 deg amplitude
    assert rom["knee_angle"] == pytest.approx(60.0, abs=0.5)      # knee flexion, biomechanics convention
    assert rom["ankle_angle"] == pytest.approx(10.0, abs=0.5)


def test_a_short_shuffle_has_short_strides_and_none_below_the_minimum():
    shuffle = stride_times(_rollouts(period=45, length=1000), range(1), control_dt=0.01)
    assert len(shuffle) == 0                                      # 0.45 s strides are below the 60-step minimum
    assert len(stride_times(_rollouts(period=65, length=1000), range(1), control_dt=0.01, min_length=60)) > 0
    assert len(stride_times(_rollouts(period=110, length=100), range(1), control_dt=0.01)) == 0  # too short
    every = stride_times(_rollouts(period=45, length=1000), range(1), control_dt=0.01,
                         min_length=ALL_STRIDES_MIN_LENGTH)
    assert len(every) >= 20                                       # counted without the minimum
    np.testing.assert_allclose(every, 0.45)


def test_gait_shape_table_reports_the_cadence_the_filter_hides():
    per = pd.DataFrame({"trial": [0, 1, 0], "target_speed": [1.25, 1.25, 0.65], "n_cycles": [2, 4, 0],
                        "n_cycles_all": [8, 8, 0], "stride_time_s": [0.62, 0.64, np.nan],
                        "stride_time_all_s": [0.5, 0.54, np.nan], "rom_hip_flexion": [30.0, 34.0, np.nan],
                        "joint_rmse": [9.0, 11.0, np.nan], "joint_rmse_all": [14.0, 16.0, np.nan]})
    truth = {v: {j: np.linspace(0, 40, 101) for j in ("hip_flexion", "knee_angle", "ankle_angle")}
             for v in (0.65, 1.25)}
    table = gait_shape_table(Evaluation(per, pd.DataFrame()), truth, {1.25: 1.07, 0.65: 1.07})
    assert table.loc[1.25, "kept_fraction"] == pytest.approx(0.375)   # (2/8 + 4/8) / 2
    assert table.loc[1.25, "stride_time_all_s"] == pytest.approx(0.52)
    assert table.loc[1.25, "stride_time_s"] == pytest.approx(0.63)
    assert table.loc[1.25, "joint_rmse_all"] == pytest.approx(15.0) and table.loc[1.25, "joint_rmse"] == 10.0
    assert np.isnan(table.loc[0.65, "kept_fraction"])                # no stride at all: not 0/0
    assert table.loc[1.25, "truth_rom_hip_flexion"] == pytest.approx(40.0)


def test_expert_stride_times_from_heel_strikes():
    n = 300
    states = {1.25: np.zeros((n, layout.KINEMATIC_OBS_DIM)), 0.65: np.zeros((n, layout.KINEMATIC_OBS_DIM))}
    segments = {1.25: [(0, 300)], 0.65: [(0, 300)]}
    heel = {1.25: {"l": [10, 110, 210], "r": [60, 160, 260]}, 0.65: {"l": [0, 150], "r": [75, 225]}}
    expert = ExpertData(states, segments, heel, {"periodic_segments": True})
    times = expert_stride_times(expert, "l", control_dt=0.01)
    assert times[1.25] == pytest.approx(1.0)                      # 100 samples, the last stride wraps around
    assert times[0.65] == pytest.approx(1.5)
    with pytest.raises(ValueError, match="side"):
        expert_stride_times(expert, "x")
