"""Joint names per limb group, the home posture and the position-servo gains.

Pure data (no MuJoCo import) so that controllers can import the names they command::

    from sim.joints import LIMB_JOINTS
    LIMB_JOINTS["head"]  # ('neck_pitch', 'neck_roll', 'neck_yaw')

Angles in [rad]; sign conventions are those of the iCub URDF (``icub-models``), plus the eye
joints Surrogate adds (``eyes_tilt``: positive looks up; ``eyes_version``: positive looks to the
robot's left; ``eyes_vergence``: positive converges, each eye turns inward by half of it).
"""

from __future__ import annotations

from dataclasses import dataclass

from schemas.robot import LIMB_GROUPS, LimbGroup

_ARM = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_prosup", "wrist_pitch", "wrist_yaw")
_LEG = ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")

LIMB_JOINTS: dict[LimbGroup, tuple[str, ...]] = {
    "eyes": ("eyes_tilt", "eyes_version", "eyes_vergence"),
    "head": ("neck_pitch", "neck_roll", "neck_yaw"),
    "torso": ("torso_pitch", "torso_roll", "torso_yaw"),
    "left_arm": tuple(f"l_{j}" for j in _ARM),
    "right_arm": tuple(f"r_{j}" for j in _ARM),
    "legs": tuple(f"l_{j}" for j in _LEG) + tuple(f"r_{j}" for j in _LEG),
}
"""Limb group → the joints a ``cmd/joints/{group}`` message may name, in a fixed order."""

ALL_JOINTS: tuple[str, ...] = tuple(name for group in LIMB_GROUPS for name in LIMB_JOINTS[group])
"""Every actuated joint, in the order of ``sim/joint_states``."""

GROUP_OF_JOINT: dict[str, LimbGroup] = {name: group for group in LIMB_GROUPS for name in LIMB_JOINTS[group]}

EYE_LIMITS: dict[str, tuple[float, float]] = {
    "eyes_tilt": (-0.6109, 0.5236),  # iCub: -35° .. 30°
    "eyes_version": (-0.8727, 0.8727),  # ±50°
    "eyes_vergence": (0.0, 1.0472),  # 0 .. 60°
}
"""Range [rad] of the eye joints Surrogate adds (iCub's head limits)."""

HOME_POSTURE: dict[str, float] = {
    # arms relaxed beside the body, elbows bent, hands clear of the thighs
    "l_shoulder_pitch": -0.35,
    "l_shoulder_roll": 0.45,
    "l_shoulder_yaw": 0.0,
    "l_elbow": 0.9,
    "r_shoulder_pitch": -0.35,
    "r_shoulder_roll": 0.45,
    "r_shoulder_yaw": 0.0,
    "r_elbow": 0.9,
}
"""Initial joint targets [rad]; joints not listed start at 0 (legs straight, head level)."""


@dataclass(frozen=True)
class ServoGains:
    """A joint position servo: ``τ = clip(kp·(q* − q) − kv·q̇, ±force_limit)``.

    ``kp`` [N·m/rad], ``kv`` [N·m·s/rad], ``force_limit`` [N·m]; ``armature`` [kg·m²] is the
    reflected rotor inertia added to the joint (it keeps the stiff small links stable).
    """

    kp: float
    kv: float
    force_limit: float
    armature: float


def servo_gains(joint: str) -> ServoGains:
    """Gains of one joint. Chosen so the iCub stands on a free base for 10 s (tilt ≤ 0.2°) and a
    0.3 rad step settles to 1° within 0.5 s on every group (``tests/test_sim_physics.py``).

    Neck and torso are stiff position servos, as the iCub's geared, position-controlled joints
    are: neck about 20 Hz (kp 1000, inertia 0.03-0.06 kg·m², over-damped), torso about 15-20 Hz
    (kp 8000, 0.5-0.85 kg·m², damping ratio 0.9-1.2). The first gains (neck kp 40, about 4.5 Hz;
    torso kp 400) let the head lose 40 % of a human head movement's jerk and the arm's swing add
    60 % to the torso's (docs/motion.md, *Table I*)."""
    if joint.startswith("eyes_"):
        return ServoGains(kp=2.0, kv=0.04, force_limit=1.0, armature=1e-3)
    if joint.startswith("neck_"):
        return ServoGains(kp=1000.0, kv=30.0, force_limit=10.0, armature=0.02)
    if joint.startswith("torso_"):
        return ServoGains(kp=8000.0, kv=150.0, force_limit=60.0, armature=0.1)
    if joint.endswith(("_hip_pitch", "_hip_roll", "_hip_yaw", "_knee", "_ankle_pitch", "_ankle_roll")):
        return ServoGains(kp=600.0, kv=15.0, force_limit=80.0, armature=0.1)
    if "wrist" in joint:
        return ServoGains(kp=30.0, kv=0.6, force_limit=8.0, armature=0.01)
    if "shoulder" in joint or "elbow" in joint:
        return ServoGains(kp=150.0, kv=6.0, force_limit=30.0, armature=0.05)
    raise KeyError(f"no servo gains for joint {joint!r}; known groups: {list(LIMB_JOINTS)}")
