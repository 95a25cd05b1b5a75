"""What the simulator publishes: joint states, wrenches, transforms, odometry, ground truth, grasp
states, the full state for renderers and the clock, from one :class:`services.sim.physics.Simulation`.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from schemas.base import Header, Message, Pose, Quaternion, Vector3
from schemas.foxglove import FrameTransforms, PoseInFrame
from schemas.registry import TRUTH_ENTITIES
from schemas.robot import HANDS, Clock, GraspState, Hand, JointState, Odometry, SimState, Wrench
from services.bus_api import Bus, Publisher
from services.sim.camera import MUJOCO_TO_OPTICAL
from services.sim.frames import (
    BASE_FRAME,
    MAP_FRAME,
    ODOM_FRAME,
    WORLD_FRAME,
    PoseXyzw,
    planar_odometry,
    relative,
    robot_frames,
    truth_poses,
    world_pose,
)
from services.sim.grasp import ContactGrasp
from services.sim.link_frames import LinkPoses, LinkTree
from services.sim.physics import Simulation
from services.sim.wrench import WristWrench
from sim.icub import urdf_path
from sim.robot import CAMERA_NAME, HAND_BODIES, ROOT_BODY
from sim.scene import SceneConfig

FIXED_LINKS_EVERY = 50
"""``sim/tf`` carries the links fixed to their parent (180 of the iCub's 213) in one message of
this many (1 Hz at 50 Hz), and in the first; the moving ones and the rest in every message."""


def _pose(p: PoseXyzw) -> Pose:
    x, y, z = (float(v) for v in p.position)
    qx, qy, qz, qw = (float(v) for v in p.quaternion)
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def _rotation(quaternion_xyzw: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of a unit quaternion ``[x, y, z, w]``."""
    x, y, z, w = (float(v) for v in quaternion_xyzw)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.array([w, x, y, z]))
    return mat.reshape(3, 3)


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
        self.links = LinkTree(sim.model, urdf_path(scene.robot))
        self._tf_count = 0
        self._world_from_odom: PoseXyzw | None = None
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
            header = pub.header(stamp, HAND_BODIES[h])  # the hand's link: a frame of sim/tf
            pub.publish(GraspState(header=header, hand=h, holding=self.grasps[h].holding))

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

    def frame_transforms(self, stamp: int, header: Header) -> FrameTransforms:
        """The tree of ``sim/tf`` at ``stamp`` [ns]: ``world → odom`` (the base's pose when the first
        transforms are published, which odometry starts from; constant), ``odom → map``
        (identity), ``odom → base``, ``base → root_link`` and every link in its parent link, and
        ``base →`` the frames that are not links (camera optical frame, palms). Built as plain
        data and validated once (faster than building each model): ~45 transforms at 50 Hz stay
        cheap in the 200 Hz loop."""
        m, d = self.sim.model, self.sim.data
        odom, _, _ = self.odometry()
        base_in_world = world_pose(m, d, "site", "base_frame")
        if self._world_from_odom is None:  # odom is the start pose: world_T_base · (odom_T_base)⁻¹ once
            odom_rot = _rotation(odom.quaternion)
            start_rot = base_in_world[1] @ odom_rot.T
            self._world_from_odom = relative(
                (np.zeros(3), np.eye(3)), (base_in_world[0] - start_rot @ odom.position, start_rot)
            )
        root = relative(base_in_world, world_pose(m, d, "body", ROOT_BODY))
        named = [
            (WORLD_FRAME, ODOM_FRAME, self._world_from_odom),
            (ODOM_FRAME, MAP_FRAME, PoseXyzw(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))),
            (ODOM_FRAME, BASE_FRAME, odom),
            (BASE_FRAME, ROOT_BODY, root),
            *((BASE_FRAME, frame, pose) for frame, pose in robot_frames(m, d).items()),
        ]
        parts = [
            LinkPoses(
                [p for p, _, _ in named],
                [c for _, c, _ in named],
                np.array([pose.position for *_, pose in named]),
                np.array([pose.quaternion for *_, pose in named]),
            ),
            self.links.moving_poses(d),
        ]
        if self._tf_count % FIXED_LINKS_EVERY == 0:
            parts.append(self.links.fixed_poses())
        self._tf_count += 1
        stamp_fields = {"sec": stamp // 1_000_000_000, "nsec": stamp % 1_000_000_000}
        rows = [
            {
                "timestamp": stamp_fields,
                "parent_frame_id": parent,
                "child_frame_id": child,
                "translation": {"x": p[0], "y": p[1], "z": p[2]},
                "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
            }
            for parent, child, p, q in zip(
                [n for part in parts for n in part.parent],
                [n for part in parts for n in part.child],
                np.concatenate([part.position for part in parts]).tolist(),
                np.concatenate([part.quaternion for part in parts]).tolist(),
                strict=True,
            )
        ]
        return FrameTransforms.model_validate({"header": header, "transforms": rows})

    def publish_frames(self, stamp: int) -> None:
        m, d = self.sim.model, self.sim.data
        odom, v, w = self.odometry()
        pub = self._pub["tf"]
        pub.publish(self.frame_transforms(stamp, pub.header(stamp)))
        pub = self._pub["odom"]
        pub.publish(Odometry(header=pub.header(stamp, ODOM_FRAME), pose=_pose(odom), linear_mps=v, angular_radps=w))
        for entity, pose in truth_poses(m, d).items():
            pub = self._pub[f"truth_{entity}"]
            header = pub.header(stamp, WORLD_FRAME)
            pub.publish(PoseInFrame(**PoseInFrame.stamp_fields(header), pose=_pose(pose)))  # type: ignore[arg-type]
