"""The sim service as its own process on a real router: what it publishes, and what it does with
good and bad commands."""

from __future__ import annotations

import os
import subprocess
import time
from collections import defaultdict

import numpy as np
import pytest
from conftest import REPO, surrogate_command

from schemas.foxglove import CameraCalibration, CompressedImage, PoseInFrame
from schemas.registry import key_for
from schemas.robot import Clock, JointCommand, JointState, SimState, Wrench
from services.bus import open_bus
from services.config import BusConfig
from services.image_codec import decode_depth_m, decode_rgb

pytestmark = pytest.mark.slow


def wait_for(predicate, timeout_s: float, what: str) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def thread_policies(pid: int) -> set[tuple[int, int]]:
    """(policy, niceness) of each thread of process ``pid``."""
    out = set()
    for tid in (int(t) for t in os.listdir(f"/proc/{pid}/task")):
        try:
            out.add((os.sched_getscheduler(tid), os.getpriority(os.PRIO_PROCESS, tid)))
        except (ProcessLookupError, PermissionError):
            continue  # ended meanwhile
    return out


def main_thread_slice_ns(pid: int) -> int | None:
    with open(f"/proc/{pid}/sched") as f:
        for line in f:
            if line.startswith("se.slice"):
                return int(float(line.split(":")[1]))
    return None


def rgb_stamps_are_states(latest: dict[str, object]) -> bool:
    """Every frame is stamped with the sim time of the state it was rendered from (5 Hz grid)."""
    rgb = latest["rgb"]
    return isinstance(rgb, CompressedImage) and (rgb.timestamp.to_ns() % 200_000_000) < 5_000_000


def test_sim_process_publishes_the_contract_and_survives_bad_commands(
    router: BusConfig, bus_env: dict[str, str]
) -> None:
    proc = subprocess.Popen(
        surrogate_command(
            "sim", "--rtf", "1.0", "--base-mode", "planar", "--camera-rate-hz", "5", "--cpu-slice-ms", "0.5"
        ),
        cwd=REPO,
        env={**bus_env, "SURROGATE_LOG": "WARNING"},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    camera = subprocess.Popen(  # renders sim/state; it builds the planar scene the state names
        surrogate_command("camera", "--rate-hz", "5"),
        cwd=REPO,
        env={**bus_env, "SURROGATE_LOG": "WARNING"},
    )
    try:
        with open_bus(router) as bus:
            counts: dict[str, int] = defaultdict(int)
            latest: dict[str, object] = {}

            def keep(name: str):  # type: ignore[no-untyped-def]
                def on(item) -> None:  # type: ignore[no-untyped-def]
                    counts[name] += 1
                    latest[name] = item.message

                return on

            subs = [
                bus.subscribe("sim/clock", callback=keep("clock")),
                bus.subscribe("sim/joint_states", callback=keep("joints")),
                bus.subscribe("sim/wrench/{hand}", "right", callback=keep("wrench")),
                bus.subscribe("sim/camera/rgb", callback=keep("rgb")),
                bus.subscribe("sim/camera/depth", callback=keep("depth")),
                bus.subscribe("sim/camera/info", callback=keep("info")),
                bus.subscribe("truth/{entity}", "marker", callback=keep("truth")),
                bus.subscribe("sim/tf", callback=keep("tf")),
                bus.subscribe("sim/state", callback=keep("state")),
            ]
            wait_for(
                lambda: all(counts[k] > 0 for k in ("rgb", "depth", "info", "joints", "wrench", "truth", "tf")),
                60.0,
                "the first camera frame and states",
            )
            assert isinstance(latest["clock"], Clock)
            state = latest["state"]
            assert isinstance(state, SimState) and state.scene["base_mode"] == "planar" and len(state.qpos) == state.nq
            assert rgb_stamps_are_states(latest)
            assert isinstance(latest["wrench"], Wrench)
            assert isinstance(latest["truth"], PoseInFrame) and latest["truth"].frame_id == "world"
            rgb, depth, info = latest["rgb"], latest["depth"], latest["info"]
            assert isinstance(rgb, CompressedImage) and rgb.format == "jpeg"
            assert decode_rgb(rgb).shape == (480, 640, 3)
            assert (
                isinstance(depth, CompressedImage) and depth.format == "png" and depth.frame_id == "head_camera_optical"
            )
            z = decode_depth_m(depth)
            assert z.shape == (480, 640)
            assert np.isfinite(z).all() and 0.05 < float(np.median(z)) < 10.0
            assert isinstance(info, CameraCalibration) and info.K[0] == pytest.approx(info.K[4])
            # in real time the renderer yields the CPU to everything else, Mesa's threads included,
            # and the sim asked for a short time slice (docs/sim.md, "Late ticks and the CPU")
            # (Zenoh may start real-time watchdog threads where it is allowed to: they are its own)
            policies = {policy for policy, _ in thread_policies(camera.pid)} - {os.SCHED_FIFO, os.SCHED_RR}
            assert policies == {os.SCHED_IDLE}
            assert min(nice for _, nice in thread_policies(camera.pid)) >= 5
            assert main_thread_slice_ns(proc.pid) in (500_000, None)

            # rates, roughly, measured against sim time
            joints0, clock0 = counts["joints"], latest["clock"].header.stamp_ns  # type: ignore[attr-defined]
            time.sleep(2.0)
            sim_elapsed = (latest["clock"].header.stamp_ns - clock0) * 1e-9  # type: ignore[attr-defined]
            rate = (counts["joints"] - joints0) / sim_elapsed
            assert 150 <= rate <= 230, f"joint states at {rate:.0f} Hz of sim time"
            assert latest["clock"].header.stamp_ns % 5_000_000 == 0  # type: ignore[attr-defined]  # a tick every 5 ms

            head = bus.publisher("cmd/joints/{group}", "head")
            bad_key = key_for("cmd/joints/{group}", bus.namespace, "head")
            bus.put_raw(bad_key, b'{"not": "a JointCommand"')  # malformed JSON
            head.publish(
                JointCommand(header=head.header(0), group="head", name=["neck_yaw", "r_elbow"], position=[0.5, 0.5])
            )  # a joint of another group: rejected whole
            head.publish(JointCommand(header=head.header(0), group="head", name=["neck_yaw"], position=[0.3]))
            arm = bus.publisher("cmd/joints/{group}", "right_arm")
            arm.publish(JointCommand(header=arm.header(0), group="right_arm", name=["r_elbow"], position=[9.0]))

            def neck_and_elbow() -> tuple[float, float]:
                state = latest["joints"]
                assert isinstance(state, JointState)
                q = state.as_dict()
                return q["neck_yaw"], q["r_elbow"]

            wait_for(lambda: abs(neck_and_elbow()[0] - 0.3) < 0.01, 10.0, "neck_yaw to reach 0.3 rad")
            _, elbow_hi = 0.0, 1.85004901  # r_elbow's upper limit [rad]: 9 rad is clamped to it
            wait_for(lambda: abs(neck_and_elbow()[1] - elbow_hi) < 0.02, 10.0, "r_elbow clamped to its limit")
            assert proc.poll() is None, "the sim died on a bad command"
            for sub in subs:
                sub.close()
    finally:
        camera.terminate()
        camera.wait(timeout=10)
        proc.terminate()
        try:
            out, _ = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
    text = out.decode(errors="replace")
    assert "rejected" in text and "r_elbow" in text, f"no logged reason in the sim's output:\n{text[-2000:]}"
    assert "clamped" in text


def test_in_lockstep_the_camera_keeps_its_niceness_and_the_normal_policy(
    router: BusConfig, bus_env: dict[str, str]
) -> None:
    """The sim waits for each frame in lockstep: a SCHED_IDLE renderer behind CPU burners would
    hold the whole run back, so the camera stays a normal process at its niceness."""
    env = {**bus_env, "SURROGATE_LOG": "WARNING", "SURROGATE_LOCKSTEP": "1"}
    camera = subprocess.Popen(surrogate_command("camera", "--rate-hz", "5"), cwd=REPO, env=env)
    sim = subprocess.Popen(
        surrogate_command("sim", "--lockstep", "--lockstep-wait-for", "camera", "--rtf", "1", "--camera-rate-hz", "5"),
        cwd=REPO,
        env=env,
    )
    try:
        with open_bus(router) as bus:
            frames: list[object] = []
            sub = bus.subscribe("sim/camera/rgb", callback=frames.append)
            wait_for(lambda: len(frames) >= 2, 90.0, "two lockstep frames")
            sub.close()
        policies = {policy for policy, _ in thread_policies(camera.pid)}
        assert os.SCHED_OTHER in policies and os.SCHED_IDLE not in policies  # (Mesa's disk cache thread is batch)
        assert min(nice for _, nice in thread_policies(camera.pid)) == 5
    finally:
        for proc in (sim, camera):
            proc.terminate()
            proc.wait(timeout=15)
