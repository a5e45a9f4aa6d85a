"""The compiled humanoid matches the tables of shared/reference/model_tables.md."""
import numpy as np
import pytest

from speedpaper import layout
from speedpaper.model import PROFILES, get_profile, load_model, total_mass

import mujoco

# (joint, type, axis, range or None, damping, stiffness, armature), from model_tables.md
JOINT_TABLE = [
    ("pelvis_tx", "slide", (1, 0, 0), None, 0, 0, 0),
    ("pelvis_tz", "slide", (0, 0, 1), None, 0, 0, 0),
    ("pelvis_ty", "slide", (0, 1, 0), None, 0, 0, 0),
    ("pelvis_tilt", "hinge", (0, 0, 1), None, 0, 0, 0),
    ("pelvis_list", "hinge", (1, 0, 0), None, 0, 0, 0),
    ("pelvis_rotation", "hinge", (0, 1, 0), None, 0, 0, 0),
    ("hip_flexion_r", "hinge", (0, 0, 1), (-0.787, 0.787), 5, 10, 0.01),
    ("hip_adduction_r", "hinge", (1, 0, 0), (-0.524, 0.524), 5, 10, 0.01),
    ("hip_rotation_r", "hinge", (0, 1, 0), (-2.0944, 2.0944), 5, 20, 0.01),
    ("knee_angle_r", "hinge", (0, 0, 1), (-2.0944, 0.174533), 1, 1, 0.01),
    ("ankle_angle_r", "hinge", (-0.105014, -0.174022, 0.979126), (-1.5708, 1.5708), 1, 10, 0.01),
    ("hip_flexion_l", "hinge", (0, 0, 1), (-0.787, 0.787), 5, 10, 0.01),
    ("hip_adduction_l", "hinge", (-1, 0, 0), (-0.524, 0.524), 5, 10, 0.01),
    ("hip_rotation_l", "hinge", (0, -1, 0), (-2.0944, 2.0944), 5, 20, 0.01),
    ("knee_angle_l", "hinge", (0, 0, 1), (-2.0944, 0.174533), 1, 1, 0.01),
    ("ankle_angle_l", "hinge", (0.105014, 0.174022, 0.979126), (-1.0472, 1.0472), 1, 10, 0.01),
    ("lumbar_extension", "hinge", (0, 0, 1), (-1.5708, 0.377), 5, 10, 0.01),
    ("lumbar_bending", "hinge", (1, 0, 0), (-0.754, 0.754), 5, 10, 0.01),
    ("lumbar_rotation", "hinge", (0, 1, 0), (-0.754, 0.754), 5, 20, 0.01),
]
MASSES = {"pelvis": 13.573, "femur_r": 10.7199, "tibia_r": 4.27289, "talus_r": 0.11525, "calcn_r": 1.44062,
          "toes_r": 0.249631, "torso": 30.9177, "humerus_r": 2.34246, "ulna_r": 0.700144, "radius_r": 0.700144,
          "hand_r": 0.527269}


@pytest.fixture(scope="module")
def model():
    return load_model("faithful")


def test_joint_table(model):
    assert model.nq == model.nv == 19 and model.nu == 13
    for i, (name, jtype, axis, rng, damping, stiffness, armature) in enumerate(JOINT_TABLE):
        j = model.joint(i)
        assert j.name == name == layout.JOINTS[i]
        expected_type = mujoco.mjtJoint.mjJNT_SLIDE if jtype == "slide" else mujoco.mjtJoint.mjJNT_HINGE
        assert j.type[0] == expected_type, name
        np.testing.assert_allclose(j.axis, np.array(axis) / np.linalg.norm(axis), atol=1e-6, err_msg=name)
        assert bool(j.limited[0]) == (rng is not None), name
        if rng is not None:
            np.testing.assert_allclose(j.range, rng, atol=1e-9, err_msg=name)
        assert model.dof_damping[i] == pytest.approx(damping), name
        assert j.stiffness[0] == pytest.approx(stiffness), name
        assert model.dof_armature[i] == pytest.approx(armature), name


def test_masses(model):
    assert total_mass(model) == pytest.approx(layout.BODY_MASS_KG, abs=1e-3)
    for body, mass in MASSES.items():
        assert model.body(body).mass[0] == pytest.approx(mass, rel=1e-6)
        mirrored = body.replace("_r", "_l")
        assert model.body(mirrored).mass[0] == pytest.approx(mass, rel=1e-6)


def test_actuators(model):
    names = [model.actuator(i).name for i in range(model.nu)]
    assert tuple(names) == layout.ACTUATORS
    np.testing.assert_allclose(model.actuator_gear[:, 0], layout.GEARS)
    np.testing.assert_allclose(model.actuator_ctrlrange, np.tile([-1.0, 1.0], (13, 1)))
    for i, joint in enumerate(layout.ACTUATED_JOINTS):
        assert model.joint(model.actuator_trnid[i, 0]).name == joint


def test_only_feet_touch_the_floor(model):
    colliding = [model.geom(g).name for g in range(model.ngeom)
                 if model.geom_contype[g] or model.geom_conaffinity[g]]
    assert sorted(colliding) == ["floor", "foot_box_l", "foot_box_r"]
    for side in "rl":
        g = model.geom(f"foot_box_{side}")
        np.testing.assert_allclose(g.size, [0.112, 0.03, 0.05])
        np.testing.assert_allclose(g.pos, [-0.09, 0.019, 0.0])
        assert g.condim[0] == 3 and g.friction[0] == 1.0
    assert model.nmesh == 0


def test_standing_pose_matches_tables(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.body("pelvis").xpos, [0, 0, 0.975], atol=1e-9)
    np.testing.assert_allclose(data.subtree_com[0], [-0.0929492, 0, 0.988734], atol=2e-6)
    np.testing.assert_allclose(data.geom("foot_box_r").xpos, [-0.0278, -0.0953, 0.0318], atol=2e-4)


def test_profiles():
    assert get_profile("faithful").integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert get_profile("fast").integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for p in PROFILES.values():
        assert p.control_dt == pytest.approx(0.01)
    m = load_model("fast")
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST and m.opt.timestep == 0.001
    with pytest.raises(ValueError, match="physics profile 'rk5'"):
        get_profile("rk5")


def test_time_at_joint_limits_counts_stops_only():
    import numpy as np

    from speedpaper import layout
    from speedpaper.bench import time_at_joint_limits
    from speedpaper.model import load_model

    model = load_model("fast")
    n_pos = layout.KINEMATIC_OBS_DIM - layout.NV
    q = np.zeros((4, n_pos))
    knee = layout.OBS_NAMES.index("q_knee_angle_l")
    q[:2, knee] = 0.2                    # beyond the +0.1745 rad stop
    q[2, knee] = -1.0                    # mid-range
    at = time_at_joint_limits(model, q)
    assert at["knee_angle_l"] == 0.5
    assert at["hip_flexion_r"] == 0.0 and "pelvis_tilt" not in at   # unlimited root joints are skipped
