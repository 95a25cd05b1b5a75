"""``look`` goals: the head and the eyes point at a point and hold it until the next goal.

A look goal (``MotionGoal(action="look", pose=<the point>)``, ``header.frame_id`` ``chest`` or
empty: the chest frame at rest, robot-fixed, x forward, y left, z up [m]) is not a plan of the
motion model: it is a fixation held for as long as no other goal arrives, the way the planner needs
it (look down at the desk while the user picks the can, at the user's head while approaching).

- **head**: the neck angles that turn the head's forward axis (the eyes' frame with the eye joints
  at zero, which carries the camera) onto the point, found by a few Newton-like steps on the
  forward kinematics (torso at rest) and clipped to the neck's range; roll stays 0. The neck moves
  there smoothly: a second-order approach capped at ``max_speed_radps`` and
  ``max_acceleration_radps2`` (well under the head's rate limits), so the camera image does not
  blur and the motion is not a jump.
- **eyes**: every tick, the vestibulo-ocular angles towards the point from the *measured* torso and
  neck (:func:`~services.limbs.eye_commands.eyes_towards`), clipped to the eyes' range: the eyes
  fixate at once and counter-rotate while the head turns, and take what the neck cannot reach.

Without an eyes controller the head alone points the camera (the eyes rest at zero), so the head
takes the whole angle it can. The goal reports ``accepted``, then ``succeeded`` once the neck (or
the eyes) are within ``tolerance_rad`` of their target, and keeps holding; a new goal of any kind
ends the look (a plan ``cancelled``-s nothing: the look simply yields).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from schemas.planner import MotionGoal
from services.limbs.eye_commands import eyes_towards
from services.limbs.goals import GoalRefused
from services.limbs.kinematics import RobotKinematics
from services.limbs.status import StatusUpdate
from services.limbs.vor import eye_angles_towards
from sim.joints import LIMB_JOINTS

if TYPE_CHECKING:
    from services.limbs.controller import LimbController

LOOK_LIMBS = ("head", "eyes")
LOOK_FRAMES = ("", "chest")
MIN_DISTANCE_M = 0.1
"""A look point nearer the eyes than this is refused (no meaningful direction)."""


class LookRefused(GoalRefused):
    """A look goal this limb will not hold; ``str(error)`` is the status detail."""


def look_point(goal: MotionGoal, limb: str) -> np.ndarray:
    """The goal's point (3,) [m, chest frame], or :class:`LookRefused` naming what is wrong."""
    if limb not in LOOK_LIMBS:
        raise LookRefused(f"a look goal is for the head or the eyes ({list(LOOK_LIMBS)}), not {limb!r}")
    if goal.pose is None:
        raise LookRefused("a look goal needs the point to look at in 'pose' (its position)")
    if goal.header.frame_id not in LOOK_FRAMES:
        raise LookRefused(f"look point in frame {goal.header.frame_id!r}: expected the chest frame {list(LOOK_FRAMES)}")
    p = goal.pose.position
    point = np.array([p.x, p.y, p.z], float)
    if not np.all(np.isfinite(point)):
        raise LookRefused(f"look point {point.tolist()} is not finite")
    return point


def neck_towards(kinematics: RobotKinematics, point_chest_m: np.ndarray, iterations: int = 6) -> np.ndarray:
    """Neck angles (pitch, roll, yaw) [rad] that point the head's forward axis at ``point_chest_m``
    (torso at rest, eyes at zero), clipped to the neck's range. Pitch and yaw turn the head like
    the eyes' tilt and version (both positive up and left), so each step adds the remaining eye
    angles to the neck's."""
    head = LIMB_JOINTS["head"]
    low, high = kinematics.limits(head)
    q = np.zeros(3)
    rest = dict.fromkeys(LIMB_JOINTS["torso"] + LIMB_JOINTS["eyes"], 0.0)
    for _ in range(iterations):
        kinematics.set_joints(rest | dict(zip(head, q.tolist(), strict=True)))
        origin, rotation = kinematics.eyes_frame_chest()
        if np.linalg.norm(point_chest_m - origin) < MIN_DISTANCE_M:
            raise LookRefused(f"look point {np.round(point_chest_m, 3).tolist()} is at the eyes: no direction")
        tilt, version, _ = eye_angles_towards(point_chest_m, origin, rotation)
        q = np.clip(q + np.array([tilt, 0.0, version]), low, high)
    return q


class LookHold:
    """The look of one limb: ``active`` while a look goal holds; :meth:`command` is its command."""

    def __init__(
        self,
        limb: str,
        kinematics: RobotKinematics,
        period_s: float,
        max_speed_radps: float = 1.0,
        max_acceleration_radps2: float = 4.0,
        time_constant_s: float = 0.25,
        tolerance_rad: float = np.deg2rad(0.5),
    ) -> None:
        self.limb = limb
        self.kinematics = kinematics
        self.period_s = period_s
        self.max_speed_radps = max_speed_radps
        self.max_acceleration_radps2 = max_acceleration_radps2
        self.time_constant_s = time_constant_s
        self.tolerance_rad = tolerance_rad
        self.goal_id = ""
        self.point_m: np.ndarray | None = None
        self.target_rad: np.ndarray | None = None  # head: the neck angles to reach
        self._position: np.ndarray | None = None
        self._velocity = np.zeros(0)
        self._arrived = False

    @property
    def active(self) -> bool:
        return self.point_m is not None

    def start(self, goal: MotionGoal, held: np.ndarray | None) -> str:
        """Hold ``goal``'s point from the posture ``held`` (the last command; ``None`` at start-up);
        returns the status detail, or raises :class:`LookRefused`."""
        point = look_point(goal, self.limb)
        target = neck_towards(self.kinematics, point) if self.limb == "head" else None
        if target is None:
            try:
                eyes_towards(self.kinematics, point, {}, {})
            except ValueError as exc:
                raise LookRefused(str(exc)) from exc
        if not self.active or self._position is None:  # a look that follows a look keeps its motion
            self._position = None if held is None else np.asarray(held, float).copy()
            self._velocity = np.zeros(len(LIMB_JOINTS[self.limb]))  # type: ignore[index]
        self.goal_id, self.point_m, self.target_rad, self._arrived = goal.goal_id, point, target, False
        where = "" if target is None else f": neck {np.round(np.rad2deg(target), 1).tolist()} deg"
        return f"look at {np.round(point, 3).tolist()} m (chest){where}, held until the next goal"

    def release(self) -> None:
        self.point_m = self.target_rad = self._position = None

    def command(
        self, held: np.ndarray, measured: dict[str, float], velocity: dict[str, float], out: list[StatusUpdate]
    ) -> np.ndarray:
        """This tick's command (k,) [rad]; appends ``succeeded`` to ``out`` when the look arrives."""
        command, arrived = self._command(held, measured, velocity)
        if arrived:
            out.append(StatusUpdate(self.goal_id, "succeeded", 1.0, "looking at the point; holding it"))
        return command

    def _command(
        self, held: np.ndarray, measured: dict[str, float], velocity: dict[str, float]
    ) -> tuple[np.ndarray, bool]:
        assert self.point_m is not None
        if self.limb == "eyes":
            low, high = self.kinematics.limits(LIMB_JOINTS["eyes"])
            angles = np.clip(eyes_towards(self.kinematics, self.point_m, measured, velocity), low, high)
            return angles, self._arrival(np.max(np.abs(angles - held)))
        assert self.target_rad is not None
        if self._position is None:
            self._position = np.asarray(held, float).copy()
        dt = self.period_s
        error = self.target_rad - self._position
        wanted = np.clip(error / self.time_constant_s, -self.max_speed_radps, self.max_speed_radps)
        step = self.max_acceleration_radps2 * dt
        self._velocity = self._velocity + np.clip(wanted - self._velocity, -step, step)
        self._position = self._position + self._velocity * dt
        return self._position.copy(), self._arrival(float(np.max(np.abs(error))))

    def _arrival(self, error_rad: float) -> bool:
        if self._arrived or error_rad > self.tolerance_rad:
            return False
        self._arrived = True
        return True


def take_look_goal(ctrl: LimbController, goal: MotionGoal, now_ns: int) -> list[StatusUpdate]:
    """The controller's part of a look goal: refuse it, or end the running or pending goal and
    hold the look (the controller's :meth:`~services.limbs.controller.LimbController.step` then
    takes its command from ``ctrl.look``)."""
    try:
        if ctrl.holding_since_ns is not None:
            raise LookRefused("holding: no recent sim/joint_states, so no goal can start until they are back")
        if goal.limb != ctrl.limb:
            raise LookRefused(f"goal {goal.goal_id!r} is for limb {goal.limb!r}, this controller drives {ctrl.limb!r}")
        detail = ctrl.look.start(goal, ctrl.limiter.position)
    except LookRefused as exc:
        return [ctrl._refused(goal.goal_id, exc)]
    out = []
    for ended, why in ((ctrl.active, "pre-empted"), (ctrl.pending, "superseded")):
        if ended is not None:
            out.append(StatusUpdate(ended.goal.goal_id, "cancelled", 0.0, f"{why} by look goal {goal.goal_id!r}"))
    ctrl.active = ctrl.pending = None
    ctrl.last_goal_id = goal.goal_id
    out.append(StatusUpdate(goal.goal_id, "accepted", 0.0, detail))
    return out
