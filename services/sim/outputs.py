"""What the simulator publishes: joint states, wrenches, transforms, odometry, ground truth, grasp
states, the full state for renderers and the clock, from one :class:`services.sim.physics.Simulation`.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from schemas.base import Message, Pose, Quaternion, Vector3
from schemas.foxglove import FrameTransform, FrameTransforms, PoseInFrame, Time
from schemas.registry import TRUTH_ENTITIES
from schemas.robot import HANDS, Clock, GraspState, Hand, JointState, Odometry, SimState, Wrench
from services.bus_api import Bus, Publisher
from services.sim.camera import MUJOCO_TO_OPTICAL
from services.sim.frames import (
    BASE_FRAME,
    ODOM_FRAME,
    WORLD_FRAME,
    PoseXyzw,
    planar_odometry,
    robot_frames,
    truth_poses,
)
from services.sim.grasp import ContactGrasp
from services.sim.physics import Simulation
from services.sim.wrench import WristWrench
from sim.robot import CAMERA_NAME
from sim.scene import SceneConfig


def _pose(p: PoseXyzw) -> Pose:
    x, y, z = (float(v) for v in p.position)
    qx, qy, qz, qw = (float(v) for v in p.quaternion)
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def _vec(v: np.ndarray) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


class SimOutputs:
    """The simulator's publishers; each ``publish_*`` sends one kind of output stamped ``stamp`` [ns]."""

    def __init__(
        self,
        bus: Bus,
        sim: Simulation,
        scene: SceneConfig,
        grasps: Mapping[Hand, ContactGrasp],
        wrenches: Mapping[Hand, WristWrench],
    ) -> None:
        self.sim = sim
        self.scene = scene
        self.grasps = grasps
        self.wrenches = wrenches
        self._camera_id = sim.model.camera(CAMERA_NAME).id
        self._pub: dict[str, Publisher[Message]] = {
            "clock": bus.publisher("sim/clock"),
            "state": bus.publisher("sim/state"),
            "joints": bus.publisher("sim/joint_states"),
            "tf": bus.publisher("sim/tf"),
            "odom": bus.publisher("sim/odom"),
        }
        for h in HANDS:
            self._pub[f"wrench_{h}"] = bus.publisher("sim/wrench/{hand}", h)
            self._pub[f"grasp_{h}"] = bus.publisher("sim/grasp/{hand}", h)
        for entity in TRUTH_ENTITIES:
            self._pub[f"truth_{entity}"] = bus.publisher("truth/{entity}", entity)

    def publish_clock(self, stamp: int, real_time_factor: float, lockstep: bool) -> None:
        pub = self._pub["clock"]
        pub.publish(Clock(header=pub.header(stamp), real_time_factor=real_time_factor, lockstep=lockstep))

    def publish_grasps(self, stamp: int) -> None:
        for h in HANDS:
            pub = self._pub[f"grasp_{h}"]
            pub.publish(GraspState(header=pub.header(stamp, h), hand=h, holding=self.grasps[h].holding))

    def publish_render_state(self, stamp: int) -> None:
        """``sim/state`` for ``surrogate camera``: qpos and the camera's twist (motion blur)."""
        m, d = self.sim.model, self.sim.data
        twist = np.zeros(6)  # [angular, linear] in MuJoCo's camera frame (x right, y up, z back)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_CAMERA, self._camera_id, twist, 1)
        pub = self._pub["state"]
        pub.publish(
            SimState(
                header=pub.header(stamp, WORLD_FRAME),
                scene=self.scene.model_dump(),  # type: ignore[arg-type]
                nq=int(m.nq),
                qpos=d.qpos.tolist(),
                head_velocity_radps=(MUJOCO_TO_OPTICAL @ twist[:3]).tolist(),
                head_linear_velocity_mps=(MUJOCO_TO_OPTICAL @ twist[3:]).tolist(),
            )
        )

    def publish_state(self, stamp: int) -> None:
        j = self.sim.joints()
        pub = self._pub["joints"]
        pub.publish(
            JointState(
                header=pub.header(stamp, BASE_FRAME),
                name=list(self.sim.joint_names),
                position=j.position.tolist(),
                velocity=j.velocity.tolist(),
                effort=j.effort.tolist(),
            )
        )
        for h in HANDS:
            reader = self.wrenches[h]
            force, torque = reader.external(self.sim.data)
            pub = self._pub[f"wrench_{h}"]
            pub.publish(
                Wrench(header=pub.header(stamp, reader.frame_id), hand=h, force=_vec(force), torque=_vec(torque))
            )

    def odometry(self) -> tuple[PoseXyzw, float, float]:
        """Base pose in ``odom`` and unicycle twist (v [m/s], ω [rad/s]); the free base does not
        walk, so its odometry stays at the start."""
        if not self.sim.planar:
            return PoseXyzw(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])), 0.0, 0.0
        dx, dy, dyaw = self.sim.base_pose_planar()
        vel = self.sim.base_velocity_planar()
        heading = self.scene.robot_yaw + dyaw
        v = float(np.cos(heading) * vel[0] + np.sin(heading) * vel[1])
        return planar_odometry(self.scene.robot_yaw, dx, dy, dyaw), v, float(vel[2])

    def publish_frames(self, stamp: int) -> None:
        m, d = self.sim.model, self.sim.data
        t = Time.from_ns(stamp)
        odom, v, w = self.odometry()
        transforms = [
            FrameTransform(
                timestamp=t,
                parent_frame_id=ODOM_FRAME,
                child_frame_id=BASE_FRAME,
                translation=_pose(odom).position,
                rotation=_pose(odom).orientation,
            )
        ]
        for frame, pose in robot_frames(m, d).items():
            p = _pose(pose)
            transforms.append(
                FrameTransform(
                    timestamp=t,
                    parent_frame_id=BASE_FRAME,
                    child_frame_id=frame,
                    translation=p.position,
                    rotation=p.orientation,
                )
            )
        pub = self._pub["tf"]
        pub.publish(FrameTransforms(header=pub.header(stamp), transforms=transforms))
        pub = self._pub["odom"]
        pub.publish(Odometry(header=pub.header(stamp, ODOM_FRAME), pose=_pose(odom), linear_mps=v, angular_radps=w))
        for entity, pose in truth_poses(m, d).items():
            pub = self._pub[f"truth_{entity}"]
            header = pub.header(stamp, WORLD_FRAME)
            pub.publish(PoseInFrame(**PoseInFrame.stamp_fields(header), pose=_pose(pose)))  # type: ignore[arg-type]
