"""The sim service's loop: drain commands, step physics, publish on sim time.

Runs on any :class:`services.bus_api.Bus` (Zenoh in the service, in-memory in unit tests).
Commands arrive on the bus's delivery thread and are queued; the loop thread applies them between
steps, so physics is single-threaded. Nothing is rendered here: every ``1/camera_rate_hz`` of sim
time the full kinematic state goes out on ``sim/state`` and ``surrogate camera`` renders it in its
own process, so the 200 Hz state stream leaves evenly (``docs/sim.md`` says why).

Each state period (5 ms) ends with ``sim/clock`` after the joint states, wrenches and whatever
else is due at that instant. With ``lockstep`` the loop then waits (:class:`LockstepGate`) until
every participant due at that tick has answered before it applies their commands and steps on.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from schemas.base import Message, Pose, Quaternion, Vector3
from schemas.foxglove import FrameTransform, FrameTransforms, PoseInFrame, Time
from schemas.registry import TRUTH_ENTITIES
from schemas.robot import (
    HANDS,
    BaseVelocity,
    Clock,
    GraspCommand,
    GraspState,
    JointCommand,
    JointState,
    Odometry,
    SimState,
    Wrench,
)
from services.bus_api import Bus, Publisher
from services.lockstep import LockstepGate, on_grid
from services.sim.camera import MUJOCO_TO_OPTICAL
from services.sim.commands import check_joint_command, clamp_base_velocity
from services.sim.config import SimConfig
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
from services.sim.pacing import Pacer
from services.sim.physics import Simulation
from services.sim.wrench import WristWrench
from services.subscription import RateLimitedLog, Received
from sim.robot import CAMERA_NAME
from sim.scene import SceneConfig


class LockstepStartError(RuntimeError):
    """Lockstep participants the sim was told to wait for did not appear."""


log = logging.getLogger("surrogate.sim")


def _pose(p: PoseXyzw) -> Pose:
    x, y, z = (float(v) for v in p.position)
    qx, qy, qz, qw = (float(v) for v in p.quaternion)
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def _vec(v: np.ndarray) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


@dataclass
class _Schedule:
    """Fires every ``period_s`` of sim time."""

    period_s: float
    next_s: float = 0.0

    def due(self, now_s: float) -> bool:
        if now_s + 1e-9 < self.next_s:
            return False
        self.next_s += self.period_s
        if self.next_s <= now_s:  # never queue up missed slots
            self.next_s = now_s + self.period_s
        return True


class SimNode:
    """The simulator on the bus. ``run(stop)`` loops until ``stop`` is set (or ``duration_s``)."""

    def __init__(self, bus: Bus, cfg: SimConfig) -> None:
        self.bus = bus
        self.cfg = cfg
        self.scene = SceneConfig(
            base_mode=cfg.base_mode,  # type: ignore[arg-type]
            robot_x=cfg.robot_x,
            robot_y=cfg.robot_y,
            robot_yaw=cfg.robot_yaw,
            timestep_s=cfg.timestep_s,
        )
        self.sim = Simulation(self.scene)
        m = self.sim.model
        self.grasps = {h: ContactGrasp(m, h, cfg.grasp_force_threshold_n) for h in HANDS}
        self.wrenches = {h: WristWrench(m, h) for h in HANDS}
        self._camera_id = m.camera(CAMERA_NAME).id
        self._commands: queue.SimpleQueue[Received[Message]] = queue.SimpleQueue()
        self._warn = RateLimitedLog(log, logging.WARNING)
        self.rejected = 0
        self.clamped = 0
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
        self._subs = [
            bus.subscribe("cmd/joints/{group}", callback=self._commands.put),
            bus.subscribe("cmd/base_velocity", callback=self._commands.put),
            bus.subscribe("cmd/grasp", callback=self._commands.put),
        ]
        self.state_period_ns = round(1e9 / cfg.state_rate_hz)
        self.render_period_ns = round(1e9 / cfg.camera_rate_hz)
        self._schedules = {
            "state": _Schedule(1.0 / cfg.state_rate_hz),
            "tf": _Schedule(1.0 / cfg.tf_rate_hz),
            "grasp": _Schedule(1.0 / cfg.grasp_rate_hz),
        }
        self.gate = LockstepGate(bus, self.state_period_ns, cfg.lockstep_timeout_s) if cfg.lockstep else None
        self.stats = {"steps": 0, "states": 0, "publish_s": 0.0, "physics_s": 0.0, "lockstep_wait_s": 0.0}
        self.command_lag_steps: dict[int, int] = {}
        """Joint commands by how many physics steps after the state they answer they were applied
        (their header stamp is that state's): 0 = at the next physics step."""

    # -- commands --------------------------------------------------------------------------
    def _note(self, key: str, text: str, rejected: bool) -> None:
        if rejected:
            self.rejected += 1
        else:
            self.clamped += 1
        self._warn(key, text, self.rejected if rejected else self.clamped)

    def apply(self, item: Received[Message]) -> None:
        """Apply one command from the wire (already decoded and schema-checked)."""
        msg = item.message
        if isinstance(msg, JointCommand):
            if msg.header.stamp_ns <= self.sim.time_ns:
                lag = round((self.sim.time_ns - msg.header.stamp_ns) / (self.sim.timestep_s * 1e9))
                self.command_lag_steps[lag] = self.command_lag_steps.get(lag, 0) + 1
            if item.param is not None and item.param != msg.group:
                self._note(item.key, f"rejected {item.key}: message says group {msg.group!r}", True)
                return
            checked = check_joint_command(msg.group, msg.name, msg.position, self.sim.joint_limits)
            if not checked.accepted:
                self._note(item.key, f"rejected {item.key}: {checked.rejected}", True)
                return
            for reason in checked.clamped:
                self._note(item.key, f"clamped on {item.key}: {reason}", False)
            self.sim.set_joint_targets(checked.targets)
        elif isinstance(msg, BaseVelocity):
            v, w, reasons = clamp_base_velocity(msg.linear_mps, msg.angular_radps)
            for reason in reasons:
                self._note(item.key, f"clamped on {item.key}: {reason}", False)
            if not self.sim.planar and (v or w):
                self._warn(item.key, "base velocity ignored: the free base does not walk (use --base-mode planar)", 1)
            self.sim.set_base_velocity(v, w)
        elif isinstance(msg, GraspCommand):
            self.grasps[msg.hand].command(msg.action, self.sim.data)

    def drain_commands(self) -> int:
        n = 0
        while True:
            try:
                item = self._commands.get_nowait()
            except queue.Empty:
                return n
            self.apply(item)
            n += 1

    # -- publishing ------------------------------------------------------------------------
    def publish_due(self) -> bool:
        """Publish what is due now; returns whether this was a state tick (ended by ``sim/clock``)."""
        now_s, stamp = self.sim.time_s, self.sim.time_ns
        s = self._schedules
        state_tick = s["state"].due(now_s)
        if state_tick:
            self.publish_state(stamp)
            self.stats["states"] += 1
        if s["tf"].due(now_s):
            self.publish_frames(stamp)
        if s["grasp"].due(now_s):
            for h in HANDS:
                pub = self._pub[f"grasp_{h}"]
                pub.publish(GraspState(header=pub.header(stamp, h), hand=h, holding=self.grasps[h].holding))
        if state_tick and self.cfg.camera and on_grid(stamp, self.render_period_ns, self.state_period_ns):
            self.publish_render_state(stamp)
        if state_tick:
            pub = self._pub["clock"]
            rtf = self.cfg.rtf or 1.0
            pub.publish(Clock(header=pub.header(stamp), real_time_factor=rtf, lockstep=self.gate is not None))
        return state_tick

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
        heading = self.cfg.robot_yaw + dyaw
        v = float(np.cos(heading) * vel[0] + np.sin(heading) * vel[1])
        return planar_odometry(self.cfg.robot_yaw, dx, dy, dyaw), v, float(vel[2])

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

    # -- loop ------------------------------------------------------------------------------
    def tick(self) -> bool:
        """Apply queued commands, advance one physics step, update grasps, publish what is due;
        returns whether it was a state tick."""
        self.drain_commands()
        t0 = time.perf_counter()
        self.sim.step()
        for grasp in self.grasps.values():
            grasp.update(self.sim.data)
        t1 = time.perf_counter()
        state_tick = self.publish_due()
        self.stats["physics_s"] += t1 - t0
        self.stats["publish_s"] += time.perf_counter() - t1
        self.stats["steps"] += 1
        return state_tick

    def _answered(self, stop: threading.Event) -> None:
        """In lockstep, wait until the tick just published has been answered."""
        if self.gate is not None:
            t0 = time.perf_counter()
            self.gate.wait(self.sim.time_ns, stop)
            self.stats["lockstep_wait_s"] += time.perf_counter() - t0

    def start_lockstep(self, stop: threading.Event) -> None:
        """Wait for the participants named in ``lockstep_wait_for`` before the first tick."""
        names = [n for n in self.cfg.lockstep_wait_for.split(",") if n.strip()]
        if self.gate is None or not names:
            return
        log.info("lockstep: waiting for %s", ", ".join(names))
        missing = self.gate.wait_for_participants([n.strip() for n in names], stop, self.cfg.lockstep_start_timeout_s)
        if missing and not stop.is_set():
            raise LockstepStartError(
                f"lockstep participants {missing} did not appear within {self.cfg.lockstep_start_timeout_s:g} s "
                f"(present: {sorted(self.gate.participants)})"
            )

    def run(self, stop: threading.Event) -> None:
        pacer = Pacer(self.cfg.rtf)
        log.info(
            "sim running: base %s, step %.4f s, rtf %s, sim/state for renderers %s%s",
            self.cfg.base_mode,
            self.sim.timestep_s,
            self.cfg.rtf or "max",
            f"at {self.cfg.camera_rate_hz:g} Hz" if self.cfg.camera else "off",
            f", lockstep (timeout {self.cfg.lockstep_timeout_s:g} s)" if self.gate else "",
        )
        self.start_lockstep(stop)
        if self.publish_due():
            self._answered(stop)
        while not stop.is_set():
            if self.cfg.duration_s and self.sim.time_s >= self.cfg.duration_s:
                break
            if self.tick():
                self._answered(stop)
            pacer.wait(self.sim.time_s)
        if self.gate is not None:
            timeouts = dict(self.gate.timeouts)
            log.info(
                "lockstep: %d ticks, %.1f s waiting, timeouts %s",
                self.gate.waits,
                self.stats["lockstep_wait_s"],
                timeouts or "none",
            )

    def close(self) -> None:
        for sub in self._subs:
            sub.close()
        if self.gate is not None:
            self.gate.close()
