"""Named indices of the model's coordinates, observations and actions.

Every other module indexes qpos / qvel / observations / actions through these names; no magic numbers.

Coordinates (radians for hinges, metres for slides):
    qpos, qvel: shape (19,), in ``JOINTS`` order.
Observation (37,) = qpos[2:] (17) + qvel (19) + target speed (1, m/s).
    The first 36 entries are the "kinematic" observation that the discriminator sees.
Action (13,) in [-1, 1], in ``ACTUATORS`` order; torque = gear * clip(action, -1, 1) in N m.
"""
from __future__ import annotations

JOINTS: tuple[str, ...] = (
    "pelvis_tx", "pelvis_tz", "pelvis_ty", "pelvis_tilt", "pelvis_list", "pelvis_rotation",
    "hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "knee_angle_r", "ankle_angle_r",
    "hip_flexion_l", "hip_adduction_l", "hip_rotation_l", "knee_angle_l", "ankle_angle_l",
    "lumbar_extension", "lumbar_bending", "lumbar_rotation",
)
NQ = NV = len(JOINTS)
QPOS = {name: i for i, name in enumerate(JOINTS)}

#: qpos entries left out of the observation: forward and lateral pelvis position.
UNOBSERVED_QPOS: tuple[str, ...] = ("pelvis_tx", "pelvis_tz")
OBSERVED_QPOS: tuple[str, ...] = JOINTS[2:]

#: Observation entry names: ``q_<joint>`` for observed positions, ``dq_<joint>`` for all velocities.
OBS_NAMES: tuple[str, ...] = (
    tuple(f"q_{j}" for j in OBSERVED_QPOS) + tuple(f"dq_{j}" for j in JOINTS) + ("target_speed",)
)
OBS = {name: i for i, name in enumerate(OBS_NAMES)}
OBS_DIM = len(OBS_NAMES)            # 37
KINEMATIC_OBS_DIM = OBS_DIM - 1     # 36: everything but the target speed
TARGET_SPEED = OBS["target_speed"]
FORWARD_VELOCITY = OBS["dq_pelvis_tx"]  # forward velocity of the pelvis origin, m/s

#: What the discriminator may see, as indices into the 36-entry kinematic observation: ``"all"`` (the
#: original: positions and velocities) or ``"positions"`` (the 17 observed positions, no velocities).
DISC_FEATURES: dict[str, tuple[int, ...]] = {
    "all": tuple(range(KINEMATIC_OBS_DIM)),
    "positions": tuple(range(len(OBSERVED_QPOS))),
}

ACTUATORS: tuple[str, ...] = (
    "mot_lumbar_ext", "mot_lumbar_bend", "mot_lumbar_rot",
    "mot_hip_flexion_r", "mot_hip_adduction_r", "mot_hip_rotation_r", "mot_knee_angle_r", "mot_ankle_angle_r",
    "mot_hip_flexion_l", "mot_hip_adduction_l", "mot_hip_rotation_l", "mot_knee_angle_l", "mot_ankle_angle_l",
)
ACTUATED_JOINTS: tuple[str, ...] = (
    "lumbar_extension", "lumbar_bending", "lumbar_rotation",
    "hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "knee_angle_r", "ankle_angle_r",
    "hip_flexion_l", "hip_adduction_l", "hip_rotation_l", "knee_angle_l", "ankle_angle_l",
)
ACT = {name: i for i, name in enumerate(ACTUATED_JOINTS)}
ACTION_DIM = len(ACTUATORS)         # 13
GEARS: tuple[float, ...] = (160, 160, 100, 275, 530, 600, 600, 500, 275, 530, 600, 600, 500)

#: Sagittal joints used in the gait analysis (paper: hip flexion, knee angle, ankle angle).
SAGITTAL = ("hip_flexion", "knee_angle", "ankle_angle")

BODY_MASS_KG = 86.6272

#: Supported commanded speeds (m/s): the paper's 13 targets 0.65 ... 1.85.
SPEED_MIN, SPEED_MAX = 0.65, 1.85
PAPER_SPEEDS: tuple[float, ...] = tuple(round(0.65 + 0.1 * i, 2) for i in range(13))
ROOT_SPEED = 1.25


def q(name: str) -> int:
    """Observation index of the position of joint ``name``."""
    return OBS[f"q_{name}"]


def dq(name: str) -> int:
    """Observation index of the velocity of joint ``name``."""
    return OBS[f"dq_{name}"]
