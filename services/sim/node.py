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

import gc
import json
import logging
import queue
import threading
import time
from pathlib import Path

from schemas.base import Message
from schemas.robot import (
    HANDS,
    BaseVelocity,
    GraspCommand,
    JointCommand,
)
from services.bus_api import Bus
from services.lockstep import LockstepGate, on_grid
from services.sim.commands import check_joint_command, clamp_base_velocity
from services.sim.config import SimConfig
from services.sim.grasp import ContactGrasp
from services.sim.outputs import SimOutputs
from services.sim.pacing import Pacer
from services.sim.physics import Simulation
from services.sim.schedule import Schedule
from services.sim.tick_timing import TickTiming
from services.sim.wrench import WristWrench
from services.subscription import RateLimitedLog, Received
from sim.scene import SceneConfig


class LockstepStartError(RuntimeError):
    """Lockstep participants the sim was told to wait for did not appear."""


log = logging.getLogger("surrogate.sim")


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
            user_x=cfg.user_x,
            user_y=cfg.user_y,
            user_yaw=cfg.user_yaw,
            timestep_s=cfg.timestep_s,
        )
        self.sim = Simulation(self.scene)
        m = self.sim.model
        self.grasps = {h: ContactGrasp(m, h, cfg.grasp_force_threshold_n) for h in HANDS}
        self.wrenches = {h: WristWrench(m, h) for h in HANDS}
        self._commands: queue.SimpleQueue[Received[Message]] = queue.SimpleQueue()
        self._warn = RateLimitedLog(log, logging.WARNING)
        self.rejected = 0
        self.clamped = 0
        self.outputs = SimOutputs(bus, self.sim, self.scene, self.grasps, self.wrenches)
        self._subs = [
            bus.subscribe("cmd/joints/{group}", callback=self._commands.put),
            bus.subscribe("cmd/base_velocity", callback=self._commands.put),
            bus.subscribe("cmd/grasp", callback=self._commands.put),
        ]
        self.state_period_ns = round(1e9 / cfg.state_rate_hz)
        self.render_period_ns = round(1e9 / cfg.camera_rate_hz)
        self._schedules = {
            "state": Schedule(1.0 / cfg.state_rate_hz),
            "tf": Schedule(1.0 / cfg.tf_rate_hz),
            "grasp": Schedule(1.0 / cfg.grasp_rate_hz),
        }
        self.gate = LockstepGate(bus, self.state_period_ns, cfg.lockstep_timeout_s) if cfg.lockstep else None
        self.stats = {"steps": 0, "states": 0, "publish_s": 0.0, "physics_s": 0.0, "lockstep_wait_s": 0.0}
        self._previous_drain_ns = 0
        self.state_out_s = 0.0
        """Wall time (monotonic) the last joint states were handed to the bus."""
        self.timing: TickTiming | None = TickTiming() if cfg.tick_timing_out else None
        self.commands_received = 0
        self.commands_held = 0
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
        """Apply every queued command; counts those that reached the bus before the previous drain
        but were applied only now (held up on their way through this process)."""
        n = 0
        drain_ns = time.time_ns()
        while True:
            try:
                item = self._commands.get_nowait()
            except queue.Empty:
                self._previous_drain_ns = drain_ns
                return n
            if isinstance(item.message, JointCommand):
                self.commands_received += 1
                if item.receive_ns < self._previous_drain_ns:
                    self.commands_held += 1
            self.apply(item)
            n += 1

    # -- publishing ------------------------------------------------------------------------
    def publish_due(self) -> bool:
        """Publish what is due now; returns whether this was a state tick (ended by ``sim/clock``)."""
        now_s, stamp = self.sim.time_s, self.sim.time_ns
        s = self._schedules
        state_tick = s["state"].due(now_s)
        out = self.outputs
        if state_tick:
            self.state_out_s = time.monotonic()
            if self.timing is not None:
                self.timing.state_out()
            out.publish_state(stamp)
            self.stats["states"] += 1
            if self.cfg.camera and on_grid(stamp, self.render_period_ns, self.state_period_ns):
                out.publish_render_state(stamp)
            # the tick goes out right after what a loop on it reads (joints, wrenches, sim/state), so
            # a 200 Hz controller can answer before the next physics step; transforms, truth and
            # grasp states follow and are read on the next tick
            out.publish_clock(stamp, self.cfg.rtf or 1.0, self.gate is not None)
        if s["tf"].due(now_s):
            out.publish_frames(stamp)
        if s["grasp"].due(now_s):
            out.publish_grasps(stamp)
        return state_tick

    # -- loop ------------------------------------------------------------------------------
    def tick(self) -> bool:
        """Apply queued commands, advance one physics step, update grasps, publish what is due;
        returns whether it was a state tick."""
        t_drain = time.perf_counter_ns()
        self.drain_commands()
        t0 = time.perf_counter_ns()
        self.sim.step()
        for grasp in self.grasps.values():
            grasp.update(self.sim.data)
        t1 = time.perf_counter_ns()
        state_tick = self.publish_due()
        t2 = time.perf_counter_ns()
        self.stats["physics_s"] += (t1 - t0) * 1e-9
        self.stats["publish_s"] += (t2 - t1) * 1e-9
        self.stats["steps"] += 1
        if self.timing is not None:
            self.timing.add("drain_ns", t0 - t_drain)
            self.timing.add("physics_ns", t1 - t0)
            self.timing.add("publish_ns", t2 - t1)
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

    def statistics(self, wall_s: float) -> dict[str, object]:
        """What the run did: steps, sim and wall time, command lag, lockstep waits."""
        lags = self.command_lag_steps
        n = sum(lags.values())
        return {
            "steps": self.stats["steps"],
            "sim_s": self.sim.time_s,
            "wall_s": wall_s,
            "real_time_factor": self.sim.time_s / wall_s if wall_s > 0 else 0.0,
            "joint_commands": n,
            "command_lag_steps": {str(k): v for k, v in sorted(lags.items())},
            "command_applied_next_step": lags.get(0, 0) / n if n else None,
            "command_applied_first_step_after_arrival": (
                1.0 - self.commands_held / self.commands_received if self.commands_received else None
            ),
            "lockstep": None
            if self.gate is None
            else {
                "ticks": self.gate.waits,
                "wait_s": self.stats["lockstep_wait_s"],
                "timeouts": dict(self.gate.timeouts),
                "participants": dict(self.gate.participants),
            },
        }

    def run(self, stop: threading.Event) -> None:
        # in lockstep the gate waits for the answers themselves: no window
        window_s = 0.0 if self.gate else self.cfg.answer_window * self.state_period_ns * 1e-9 / (self.cfg.rtf or 1.0)
        pacer = Pacer(self.cfg.rtf, max_hold_s=window_s)  # behind schedule by more: catch up, no hold
        log.info(
            "sim running: base %s, step %.4f s, rtf %s, sim/state for renderers %s%s",
            self.cfg.base_mode,
            self.sim.timestep_s,
            self.cfg.rtf or "max",
            f"at {self.cfg.camera_rate_hz:g} Hz" if self.cfg.camera else "off",
            f", lockstep (timeout {self.cfg.lockstep_timeout_s:g} s)" if self.gate else "",
        )
        self.bus.ready()
        self.start_lockstep(stop)
        gc.collect()
        gc.freeze()  # a full collection over the model and the imported modules stalls a step by tens of ms
        wall_start = time.perf_counter()
        if self.publish_due():
            self._answered(stop)
        while not stop.is_set():
            if self.cfg.duration_s and self.sim.time_s >= self.cfg.duration_s:
                break
            if self.tick():
                self._answered(stop)
                # pace per state period, not per physics step: the step after a state waits for
                # wall time, the one in between (no one sees its state) follows at once, so a
                # command answering a state has the whole 5 ms period to arrive before the next step;
                # a state that left late still gets the answer window (the schedule stays put)
                not_before = self.state_out_s + window_s if window_s else None
                if self.timing is None:
                    pacer.wait(self.sim.time_s, not_before)
                else:
                    self.timing.end_period()
                    self.timing.before_sleep()
                    due = pacer.wait(self.sim.time_s, not_before)
                    self.timing.woke(0 if due is None else round(due * 1e9))
        stats = self.statistics(time.perf_counter() - wall_start)
        if self.gate is not None:
            log.info(
                "lockstep: %d ticks, %.1f s waiting, timeouts %s",
                self.gate.waits,
                self.stats["lockstep_wait_s"],
                dict(self.gate.timeouts) or "none",
            )
        if self.timing is not None:
            self.timing.write(self.cfg.tick_timing_out)
            self.timing.close()
            stats["tick_timing"] = self.timing.summary()
        if self.cfg.stats_out:
            Path(self.cfg.stats_out).write_text(json.dumps(stats, indent=1) + "\n")

    def close(self) -> None:
        for sub in self._subs:
            sub.close()
        if self.gate is not None:
            self.gate.close()
