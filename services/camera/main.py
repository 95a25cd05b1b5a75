"""``surrogate camera``: the RGB-D head camera, rendered from ``sim/state`` in its own process.

Subscribes ``sim/state`` (the simulator's full kinematic state, 15 Hz) and publishes
``sim/camera/rgb`` (JPEG, ``--jpeg-quality``), ``sim/camera/depth`` (z-depth as a lossless 16-bit
PNG in millimetres) and ``sim/camera/info`` for every state on its period, as
``foxglove.CompressedImage`` (encoded and decoded only by :mod:`services.image_codec`; compressing
here rather than in the recorder is measured in docs/recording.md), stamped with the state's sim time, in the
optical frame ``head_camera_optical`` (OpenCV: z forward, x right, y down). The sensor's noise
(:mod:`services.camera.noise`: an Asus Xtion's depth noise, missing depth as 0, colour noise,
motion blur from the head's velocity in the state) is on by default, seeded per frame by
``(--noise-seed, stamp)`` so runs repeat; ``--no-noise`` publishes the clean renders.

Rendering here rather than in the physics loop keeps the 200 Hz state stream even (a 640x480
frame costs ~40 ms of software rendering and ~10 ms of encoding, held the GIL, and stalled the
physics thread) and lets a second camera, or a renderer on another machine, come for free: any
number of ``surrogate camera`` processes can render the same states. In lockstep the camera is
a participant: the sim waits for each frame before stepping past its tick.

    surrogate camera [--rate-hz 15] [--width 640 --height 480]
"""

from __future__ import annotations

import logging
import os
import sys
import threading

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede importing mujoco

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from schemas.foxglove import CameraCalibration
from schemas.robot import SimState
from services.bus_api import Bus
from services.cpu_priority import lower_priority
from services.image_codec import DEFAULT_JPEG_QUALITY, DEFAULT_PNG_LEVEL, compressed_depth, compressed_rgb
from services.runtime import service_main
from services.ticks import ticks

log = logging.getLogger("surrogate.camera")
OPTICAL_FRAME = "head_camera_optical"


class CameraConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    rate_hz: float = Field(default=15.0, gt=0, description="frames per second of sim time (match sim --camera-rate-hz)")
    width: int = Field(default=640, gt=0, le=1280)
    height: int = Field(default=480, gt=0, le=960)
    participant: str = Field(default="camera", pattern=r"^[a-z0-9_]+$", description="lockstep participant name")
    noise: bool = Field(
        default=True, description="the sensor noise model (Asus Xtion: docs/vision.md); --no-noise: clean renders"
    )
    noise_seed: int = Field(default=0, ge=0, description="seed of the noise; each frame's from (seed, stamp)")
    jpeg_quality: int = Field(
        default=DEFAULT_JPEG_QUALITY, ge=1, le=100, description="JPEG quality of sim/camera/rgb (vision reads it)"
    )
    png_level: int = Field(
        default=DEFAULT_PNG_LEVEL, ge=0, le=9, description="zlib level of the depth PNG (lossless at any level)"
    )
    sched_idle: bool = Field(
        default=True,
        description="in real time (not lockstep) render under SCHED_IDLE: only on CPU that nothing else wants, "
        "so the 200 Hz physics loop is never queued behind a frame",
    )
    niceness: int = Field(
        default=5,
        ge=0,
        le=19,
        description="run this much nicer than a default process: on a busy machine the 200 Hz physics loop gets "
        "the CPU before the 15 Hz renderer (0: same priority)",
    )


class CameraNode:
    """Renders the newest state on each tick and publishes the three camera keys."""

    def __init__(self, bus: Bus, cfg: CameraConfig) -> None:
        from services.camera.renderer import StateRenderer
        from sim.scene import SceneConfig

        self.cfg = cfg
        from services.camera.noise_config import CameraNoiseConfig

        self.renderer = StateRenderer(cfg.width, cfg.height, SceneConfig())  # the default scene, built up front
        self.noise = CameraNoiseConfig(enabled=cfg.noise, seed=cfg.noise_seed)
        self.states = bus.subscribe("sim/state")
        self._pub = {name: bus.publisher(f"sim/camera/{name}") for name in ("rgb", "depth", "info")}
        self.last_stamp_ns = -1
        self.frames = 0
        self.failures = 0
        self.missing = 0

    def step(self, tick_ns: int | None = None) -> bool:
        """Render and publish the newest state if it is new; returns whether a frame went out.
        ``tick_ns``: the lockstep tick being answered (its state should be the newest)."""
        from services.camera.renderer import StateMismatch

        item = self.states.latest()
        state = item.message if item is not None else None
        assert state is None or isinstance(state, SimState)
        if tick_ns is not None and (state is None or state.header.stamp_ns != tick_ns):
            self.missing += 1
            log.warning(
                "lockstep tick at %.3f s but the newest sim/state is from %s (%d so far)",
                tick_ns * 1e-9,
                "nothing" if state is None else f"{state.header.stamp_ns * 1e-9:.3f} s",
                self.missing,
            )
        if state is None or state.header.stamp_ns == self.last_stamp_ns:
            return False
        self.last_stamp_ns = state.header.stamp_ns
        try:
            frame = self.renderer.render(state)
        except (StateMismatch, ValueError) as exc:
            self.failures += 1
            log.error("cannot render sim/state at %.3f s: %s", state.header.stamp_ns * 1e-9, exc)
            return False
        rgb, depth = frame.rgb, frame.depth
        if self.noise.enabled:
            from services.camera.noise import CameraMotion, apply_camera_noise

            motion = CameraMotion(np.array(state.head_linear_velocity_mps), np.array(state.head_velocity_radps))
            rgb, depth = apply_camera_noise(
                rgb, depth, self.renderer.intrinsics.matrix(), state.header.stamp_ns, self.noise, motion
            )
        self.publish(frame.stamp_ns, rgb, depth)
        self.frames += 1
        return True

    def publish(self, stamp_ns: int, rgb: np.ndarray, depth: np.ndarray) -> None:
        """Publish one frame: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) [m] (0: no reading)."""
        k = self.renderer.intrinsics
        w, h = k.width, k.height
        pub = self._pub["rgb"]
        pub.publish(compressed_rgb(pub.header(stamp_ns, OPTICAL_FRAME), rgb, self.cfg.jpeg_quality))
        pub = self._pub["depth"]
        pub.publish(compressed_depth(pub.header(stamp_ns, OPTICAL_FRAME), depth, self.cfg.png_level))
        pub = self._pub["info"]
        header = pub.header(stamp_ns, OPTICAL_FRAME)
        pub.publish(
            CameraCalibration(
                **CameraCalibration.stamp_fields(header),
                width=w,
                height=h,  # type: ignore[arg-type]
                K=[k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
                P=[k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            )
        )

    def close(self) -> None:
        self.states.close()
        self.renderer.close()


def run(bus: Bus, cfg: CameraConfig, stop: threading.Event) -> None:
    lower_priority(cfg.niceness)  # every thread, Zenoh's included; needs no privilege
    node = CameraNode(bus, cfg)
    log.info("rendering sim/state at %g Hz, %dx%d", cfg.rate_hz, cfg.width, cfg.height)
    idle_checked = False
    try:
        for tick in ticks(bus, 1.0 / cfg.rate_hz, stop, participant=cfg.participant):
            if not idle_checked:
                idle_checked = True
                if cfg.sched_idle and not tick.lockstep:
                    # real time: render only on CPU nobody else wants (Mesa's threads included). In
                    # lockstep the sim waits for every frame, so the camera keeps its niceness: as
                    # SCHED_IDLE behind CPU burners a frame would take seconds
                    lower_priority(cfg.niceness, idle=True)
                    log.info("real time: rendering under SCHED_IDLE")
            node.step(tick.stamp_ns if tick.lockstep else None)
    finally:
        log.info("%d frames rendered, %d states refused", node.frames, node.failures)
        node.close()


def main(argv: list[str] | None = None) -> int:
    return service_main("camera", CameraConfig, run, argv, description=__doc__)


if __name__ == "__main__":
    sys.exit(main())
