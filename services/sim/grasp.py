"""The hand's grasp: a *contact-activated weld grasp* (named as such in the docs), and its
*forearm grip*.

The iCub hands of ``icub-models`` have no fingers. A hand that is told to ``grasp`` becomes
*armed*; as soon as the summed normal force between any of its geoms and a graspable object
exceeds ``force_threshold_n``, a weld constraint ties the object to the hand at their relative
pose of that instant (no jump). While held, the object stops colliding with the robot (the weld
and the hand's contacts would otherwise fight, and the wrist would read that fight); it still
collides with the world, so it can be put down. ``release`` deactivates the weld and restores the
object's collisions. Seed 001's grasp is likewise triggered by a force threshold.

**The forearm grip** (raise-arm): an armed hand pressing the user's arm (``sim.people``, hinged at
the shoulder and the elbow) harder than the same threshold pins the pressed point (the mean of the
contact points) to the hand with a ``connect`` equality: the point goes where the hand goes and the
arm turns about its hinges to follow, its orientation free, as a hand closed round a forearm does.
It reports ``holding`` = ``user_forearm`` (vision's id of the part); the arm stops colliding with
the robot while gripped, and ``release`` lets it go (gravity lowers it onto the armrest).
"""

from __future__ import annotations

from typing import Literal

import mujoco
import numpy as np

from sim.people import USER_ARM_BODY, forearm_grip_name
from sim.robot import GRASPABLE, HAND_BODIES, ROBOT_CONTYPE, grasp_equality_name

GraspPhase = Literal["open", "armed", "holding"]
FOREARM = "user_forearm"
"""What ``holding`` says while the forearm grip holds."""


class ContactGrasp:
    """Grasp state machine of one hand: ``open`` → (``grasp``) ``armed`` → (contact) ``holding``."""

    def __init__(self, model: mujoco.MjModel, hand: str, force_threshold_n: float = 1.0) -> None:
        if hand not in HAND_BODIES:
            raise ValueError(f"no hand {hand!r}; choose one of {list(HAND_BODIES)}")
        self.model = model
        self.hand = hand
        self.force_threshold_n = force_threshold_n
        self.hand_body = model.body(HAND_BODIES[hand]).id
        self._objects = {obj: model.body(obj).id for obj in GRASPABLE}
        self._welds = {obj: model.equality(grasp_equality_name(hand, obj)).id for obj in GRASPABLE}
        self._grip = -1  # the forearm grip's equality, if the scene has the user
        try:
            self._grip = model.equality(forearm_grip_name(hand)).id
            self._objects[FOREARM] = model.body(USER_ARM_BODY).id
        except KeyError:
            pass
        self._geoms = {obj: np.flatnonzero(model.geom_bodyid == body) for obj, body in self._objects.items()}
        self._conaffinity = {obj: model.geom_conaffinity[geoms].copy() for obj, geoms in self._geoms.items()}
        self.phase: GraspPhase = "open"
        self.holding = ""
        self._wrench = np.zeros(6)

    def command(self, action: Literal["grasp", "release"], data: mujoco.MjData) -> None:
        if action == "grasp":
            if self.phase == "open":
                self.phase = "armed"
        elif action == "release":
            for obj, eq in self._equalities().items():
                if data.eq_active[eq]:
                    data.eq_active[eq] = 0
                    self.model.geom_conaffinity[self._geoms[obj]] = self._conaffinity[obj]
            self.phase, self.holding = "open", ""
        else:
            raise ValueError(f"grasp action {action!r} is not 'grasp' or 'release'")

    def _equalities(self) -> dict[str, int]:
        return self._welds | ({FOREARM: self._grip} if self._grip >= 0 else {})

    def _contacts(self, data: mujoco.MjData, obj: str) -> list[int]:
        m, target = self.model, self._objects[obj]
        return [
            i
            for i in range(data.ncon)
            if {m.geom_bodyid[data.contact[i].geom1], m.geom_bodyid[data.contact[i].geom2]} == {self.hand_body, target}
        ]

    def contact_force(self, data: mujoco.MjData, obj: str) -> float:
        """Summed normal contact force [N] between this hand's geoms and ``obj``'s geoms."""
        total = 0.0
        for i in self._contacts(data, obj):
            mujoco.mj_contactForce(self.model, data, i, self._wrench)
            total += abs(self._wrench[0])
        return total

    def update(self, data: mujoco.MjData) -> None:
        """Call after each step: an armed hand closes on the first object pressed hard enough."""
        if self.phase != "armed":
            return
        for obj in self._objects:
            if self.contact_force(data, obj) > self.force_threshold_n:
                if obj == FOREARM:
                    self._pin(data)
                else:
                    self._attach(data, obj)
                return

    def _attach(self, data: mujoco.MjData, obj: str) -> None:
        m = self.model
        weld = self._welds[obj]
        hand, body = self.hand_body, self._objects[obj]
        # relative pose of the object in the hand frame, so activation moves nothing
        rot_hand = data.xmat[hand].reshape(3, 3)
        rel_pos = rot_hand.T @ (data.xpos[body] - data.xpos[hand])
        inv_hand = np.zeros(4)
        mujoco.mju_negQuat(inv_hand, data.xquat[hand])
        rel_quat = np.zeros(4)
        mujoco.mju_mulQuat(rel_quat, inv_hand, data.xquat[body])
        m.eq_data[weld, 0:3] = 0.0  # anchor at the object's origin
        m.eq_data[weld, 3:6] = rel_pos
        m.eq_data[weld, 6:10] = rel_quat
        data.eq_active[weld] = 1
        m.geom_conaffinity[self._geoms[obj]] = self._conaffinity[obj] & ~ROBOT_CONTYPE
        self.phase, self.holding = "holding", obj

    def gripped_point(self, data: mujoco.MjData) -> np.ndarray | None:
        """Where the forearm's gripped point is now (3,) [m, world], while the forearm grip holds."""
        if self.holding != FOREARM:
            return None
        arm = self._objects[FOREARM]
        return data.xpos[arm] + data.xmat[arm].reshape(3, 3) @ self.model.eq_data[self._grip, 3:6]

    def _pin(self, data: mujoco.MjData) -> None:
        """The forearm grip: the pressed point, in the hand's and in the arm's frame, joined."""
        m = self.model
        point = np.mean([data.contact[i].pos for i in self._contacts(data, FOREARM)], axis=0)
        hand, arm = self.hand_body, self._objects[FOREARM]
        m.eq_data[self._grip, 0:3] = data.xmat[hand].reshape(3, 3).T @ (point - data.xpos[hand])
        m.eq_data[self._grip, 3:6] = data.xmat[arm].reshape(3, 3).T @ (point - data.xpos[arm])
        data.eq_active[self._grip] = 1
        m.geom_conaffinity[self._geoms[FOREARM]] = self._conaffinity[FOREARM] & ~ROBOT_CONTYPE
        self.phase, self.holding = "holding", FOREARM
