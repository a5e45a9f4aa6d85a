"""Evaluation helpers that describe the gait's shape: stride time and range of motion."""
import numpy as np
import pytest

from speedpaper import layout
from speedpaper.evaluate import Rollouts, episode_strides, mean_cycle, range_of_motion, stride_times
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
