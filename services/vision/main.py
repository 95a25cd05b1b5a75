"""``surrogate vision``: the head camera's frames in, detections, the camera's map pose and the
memorised objects out.

Subscribes ``sim/camera/{rgb,depth,info}`` (matched by stamp), ``sim/tf`` (``base →
head_camera_optical`` from the encoders) and ``sim/odom`` (never ``truth/*``). On each tick of
``ticks(bus, 1/15, stop, participant="vision")`` (a lockstep participant) it processes every
camera frame completed since the last tick, once, in stamp order:

1. the frame is decoded and checked (:mod:`.frame_inputs`); a frame of the wrong size or
   encoding, depth with NaN or no reading at all, no usable calibration, a part out of order, or
   no odometry at its stamp is skipped with a logged reason and gives no detection (a frame
   whose odometry has not arrived yet waits for it first, up to :data:`MAX_WAITING_FRAMES`);
2. SLAM (:mod:`.slam.tracker`) updates the camera's pose in ``map``;
3. the light detectors (:mod:`.detectors`: the markers) run on the frame; the heavy ones (the
   can, the forearm) each run in a child process (:mod:`.detector_process`) on the newest frame
   whenever they are free, and their results are collected as they finish (in lockstep: exactly
   ``--heavy-latency-frames`` frames after submission, so a run is deterministic). Each detection
   gets its map pose and goes into the object memory (:mod:`.object_memory`) at the stamp of the
   frame it was measured in;
4. it publishes ``vision/detections`` (optical frame, with ``map_pose``; a heavy detector's
   newest result is carried into every frame, :mod:`.carried`, with ``measured_at``),
   ``vision/camera_pose`` (``foxglove.PoseInFrame`` in ``map``), ``vision/objects`` (every
   memorised object, for the planner) and ``vision/object_poses`` (the same poses as
   ``foxglove.PosesInFrame``).

In lockstep the camera's frame for a tick arrives after that tick, so it is processed on the
next one (one frame, 67 ms, of latency).

    surrogate vision [--detectors marker,can,forearm] [--no-slam] [--heavy-latency-frames 3]
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from collections import Counter

import numpy as np

from schemas.base import Pose, Quaternion, Time, Vector3
from schemas.foxglove import CameraCalibration, CompressedImage, FrameTransforms, PoseInFrame, PosesInFrame, RawImage
from schemas.robot import Odometry
from schemas.vision import Detection, Detections, MemorisedObject, MemorisedObjects
from services.bus_api import Bus
from services.runtime import service_main
from services.ticks import ticks
from services.vision.carried import Measurement, carry
from services.vision.config import VisionConfig
from services.vision.detector_worker import HeavyJob
from services.vision.detectors import (
    DETECTORS,
    Detector,
    FrameContext,
    build_detectors,
    check_detector_names,
    detection_covariance,
)
from services.vision.frame_inputs import (
    OPTICAL_FRAME,
    CameraOdometry,
    FrameMatcher,
    RgbdFrame,
    decode_frame,
    pose_matrix,
)
from services.vision.heavy_detectors import HeavyDetectors
from services.vision.object_memory import ObjectMemory, to_map
from services.vision.slam import se3
from sim.textures import HMD_MARKER_ID

log = logging.getLogger("surrogate.vision")
MAP_FRAME = "map"
HMD_MARKER = f"marker_{HMD_MARKER_ID}"
MAX_WAITING_FRAMES = 4
"""Frames held for odometry that has not arrived yet (each then processed, or skipped with the reason)."""


def wire_pose(matrix: np.ndarray) -> Pose:
    x, y, z = (float(v) for v in matrix[:3, 3])
    qx, qy, qz, qw = (float(v) for v in se3.rotation_to_quaternion_xyzw(matrix[:3, :3]))
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


class VisionNode:
    """The service's state; :meth:`step` once per tick."""

    def __init__(
        self,
        bus: Bus,
        cfg: VisionConfig,
        detectors: list[tuple[str, Detector]] | None = None,
        heavy_detectors: list[tuple[str, Detector]] | None = None,
    ) -> None:
        from services.vision.slam.tracker import RgbdSlam

        self.cfg = cfg
        names = [n for n in cfg.detectors.split(",") if n]
        check_detector_names(names)
        heavy = [n for n in names if DETECTORS[n].heavy]
        self.detectors = detectors if detectors is not None else build_detectors([n for n in names if n not in heavy])
        in_threads = heavy_detectors if heavy_detectors is not None else []
        in_processes = heavy if heavy_detectors is None else []
        self.heavy = HeavyDetectors(in_threads, cfg.heavy_latency_frames, cfg.heavy_nice, in_processes)
        self.slam = RgbdSlam() if cfg.slam else None
        self.memory = ObjectMemory(drift_m_per_sqrt_s=cfg.memory_drift_m_per_sqrt_s)
        self.matcher = FrameMatcher()
        self.odometry = CameraOdometry()
        self.subs = {part: bus.subscribe(f"sim/camera/{part}", depth=8) for part in ("rgb", "depth", "info")}
        self.tf = bus.subscribe("sim/tf", depth=64)
        self.odom = bus.subscribe("sim/odom", depth=64)
        self.pub = {
            name: bus.publisher(f"vision/{name}") for name in ("detections", "camera_pose", "objects", "object_poses")
        }
        self.frames = 0
        self.waiting: list[RgbdFrame] = []
        """Decoded frames waiting for their odometry, oldest first."""
        self.skipped: Counter[str] = Counter()
        self.seconds = 0.0

    def step(self, lockstep: bool = False) -> int:
        """Process every frame completed since the last call; returns how many were processed.
        ``lockstep``: collect the heavy detectors' results at fixed frames (deterministic)."""
        for item in self.odom.drain():
            assert isinstance(item.message, Odometry)
            self.odometry.add_odometry(item.message)
        for item in self.tf.drain():
            assert isinstance(item.message, FrameTransforms)
            self.odometry.add_transforms(item.message)
        for part, sub in self.subs.items():
            for item in sub.drain():
                assert isinstance(item.message, CompressedImage | RawImage | CameraCalibration)
                reason = self.matcher.add(part, item.message)
                if reason is not None:
                    self._skip(reason)
        frames, reasons = self.matcher.complete()
        for reason in reasons:
            self._skip(reason)
        for stamp, parts in frames:
            frame = decode_frame(stamp, parts)
            if isinstance(frame, str):
                self._skip(frame)
            else:
                self.waiting.append(frame)
        done = 0
        while self.waiting and self.odometry.caught_up(self.waiting[0].stamp_ns):
            started = time.perf_counter()
            done += self.process(self.waiting.pop(0), lockstep)
            self.seconds += time.perf_counter() - started
        # frames whose odometry has not come (on loaded cores it can arrive after the camera's
        # frame) wait for it, a few at most; the oldest is then processed with what there is
        while len(self.waiting) > MAX_WAITING_FRAMES:
            started = time.perf_counter()
            done += self.process(self.waiting.pop(0), lockstep)
            self.seconds += time.perf_counter() - started
        return done

    def process(self, frame: RgbdFrame, lockstep: bool = False) -> bool:
        odom_from_camera = self.odometry.at(frame.stamp_ns)
        if isinstance(odom_from_camera, str):
            self._skip(odom_from_camera)
            return False
        if self.slam is not None:
            estimate = self.slam.update(frame.stamp_ns, frame.depth, frame.intrinsics, odom_from_camera)
            map_from_camera, camera_covariance = estimate.map_from_camera, estimate.covariance
        else:
            map_from_camera, camera_covariance = odom_from_camera, np.zeros((6, 6))
        context = FrameContext(stamp_ns=frame.stamp_ns)
        detections: list[Detection] = []
        for name, detector in self.detectors:
            try:
                found = detector(frame.rgb, frame.depth, frame.intrinsics, context)
            except Exception:  # a detector's bug must not stop the others or the service
                log.exception("detector %s failed on the frame at %.3f s", name, frame.stamp_ns * 1e-9)
                continue
            for detection in found:
                measured = self._measure(detection, map_from_camera, camera_covariance, frame.stamp_ns)
                detections.append(measured.detection)
        for name, result in self.heavy.collect(self.frames, lockstep):
            job = result.job
            self.heavy.latest[name] = [
                self._measure(d, job.map_from_camera, job.camera_covariance, job.frame.stamp_ns)
                for d in result.detections
            ]
        if self.heavy.workers:
            marker = self._hmd_marker(detections, map_from_camera)
            context = FrameContext(hmd_marker_in_camera=marker, stamp_ns=frame.stamp_ns)
            self.heavy.submit(HeavyJob(frame, context, map_from_camera, camera_covariance, self.frames))
        for measurements in self.heavy.latest.values():
            for m in measurements:
                if frame.stamp_ns - m.stamp_ns <= self.cfg.carry_s * 1e9:
                    detections.append(carry(m, map_from_camera, frame.stamp_ns, frame.intrinsics, wire_pose))
        self.publish(frame.stamp_ns, detections, map_from_camera)
        self.frames += 1
        return True

    def _measure(
        self, detection: Detection, map_from_camera: np.ndarray, camera_covariance: np.ndarray, stamp_ns: int
    ) -> Measurement:
        """The detection's map pose, memorised at ``stamp_ns`` (the stamp of its frame)."""
        map_pose, map_covariance = to_map(
            map_from_camera, camera_covariance, pose_matrix(detection.pose), detection_covariance(detection)
        )
        self.memory.observe(detection.object_id, detection.kind, map_pose, map_covariance, stamp_ns)
        with_map = detection.model_copy(update={"map_pose": wire_pose(map_pose)})
        return Measurement(with_map, map_pose, map_covariance, stamp_ns)

    def _hmd_marker(self, detections: list[Detection], map_from_camera: np.ndarray) -> np.ndarray | None:
        """``T_camera_marker`` of the HMD marker: seen in this frame, else from the memory."""
        for detection in detections:
            if detection.object_id == HMD_MARKER:
                return pose_matrix(detection.pose)
        remembered = self.memory.get(HMD_MARKER)
        return None if remembered is None else se3.inverse(map_from_camera) @ remembered.map_from_object

    def publish(self, stamp_ns: int, detections: list[Detection], map_from_camera: np.ndarray) -> None:
        pub = self.pub["detections"]
        pub.publish(Detections(header=pub.header(stamp_ns, OPTICAL_FRAME), detections=detections))
        pub = self.pub["camera_pose"]
        header = pub.header(stamp_ns, MAP_FRAME)
        pub.publish(PoseInFrame(**PoseInFrame.stamp_fields(header), pose=wire_pose(map_from_camera)))
        seen = {d.object_id for d in detections}
        entries = self.memory.objects(stamp_ns)
        objects = [
            MemorisedObject(
                object_id=e.object_id,
                kind=e.kind,  # type: ignore[arg-type]
                pose=wire_pose(e.map_from_object),
                covariance=[float(v) for v in e.covariance.reshape(-1)],
                last_seen=Time.from_ns(e.last_seen_ns),
                sightings=e.sightings,
                in_view=e.object_id in seen,
            )
            for e in entries
        ]
        pub = self.pub["objects"]
        pub.publish(MemorisedObjects(header=pub.header(stamp_ns, MAP_FRAME), objects=objects))
        pub = self.pub["object_poses"]
        header = pub.header(stamp_ns, MAP_FRAME)
        pub.publish(PosesInFrame(**PosesInFrame.stamp_fields(header), poses=[o.pose for o in objects]))

    def _skip(self, reason: str) -> None:
        kind = reason.split(" at ")[0].split(":")[0]
        self.skipped[kind] += 1
        if self.skipped[kind] in (1, 10, 100) or self.skipped[kind] % 1000 == 0:
            log.warning("vision frame skipped (%d of this kind): %s", self.skipped[kind], reason)

    def close(self) -> None:
        self.heavy.close()
        for sub in (*self.subs.values(), self.tf, self.odom):
            sub.close()


def run(bus: Bus, cfg: VisionConfig, stop: threading.Event) -> None:
    node = VisionNode(bus, cfg)
    log.info(
        "vision: detectors %s, heavy detectors on workers %s, SLAM %s",
        [n for n, _ in node.detectors],
        node.heavy.names,
        "on" if node.slam else "off",
    )
    started_cpu = time.process_time()
    try:
        for tick in ticks(bus, 1.0 / cfg.rate_hz, stop, participant=cfg.participant):
            node.step(tick.lockstep)
    finally:
        per_frame = 1000 * node.seconds / node.frames if node.frames else 0.0
        # the whole process's CPU (frame loop, bus threads, waiting for ticks) over its frames;
        # the heavy detectors' child processes are counted in their own summary
        cpu_per_frame = 1000 * (time.process_time() - started_cpu) / node.frames if node.frames else 0.0
        log.info(
            "%d frames processed (%.1f ms each, %.1f ms CPU each), heavy detectors: %s, skipped: %s",
            node.frames,
            per_frame,
            cpu_per_frame,
            node.heavy.summary(),
            dict(node.skipped) or "none",
        )
        node.close()


def main(argv: list[str] | None = None) -> int:
    return service_main("vision", VisionConfig, run, argv, description=__doc__)


if __name__ == "__main__":
    sys.exit(main())
