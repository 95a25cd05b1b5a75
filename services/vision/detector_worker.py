"""Heavy detectors off the frame loop: one worker thread per detector, one frame at a time.

The textured can (tracking ~70 ms a frame, a re-detection ~0.4 s) and the forearm (ICP tracking
~70 ms, a registration ~1 s) do not fit the camera's 67 ms period beside SLAM and the markers on
this machine's cores. So the service hands each heavy detector the newest frame it has processed
whenever that detector is free (*latest* policy: frames that arrive while it works are not queued
for it), and takes the result when it is done; light detectors and SLAM still see every frame.

:class:`DetectorWorker` is the thread; the service decides when to collect
(:meth:`DetectorWorker.poll` in real time, :meth:`DetectorWorker.wait` at a fixed number of
frames after submission in lockstep, so a lockstep run is deterministic: what a result holds and
which frame publishes it depend on the frames only, never on the machine's speed). The thread
runs at a lower scheduling priority (``nice``), so the frame loop, the sim and the camera come
first on busy cores. A detector that raises gives a result with ``error`` set; the thread goes on.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from dataclasses import dataclass

import numpy as np

from schemas.vision import Detection
from services.vision.detectors import Detector, FrameContext
from services.vision.frame_inputs import RgbdFrame

log = logging.getLogger("surrogate.vision")


@dataclass(frozen=True)
class HeavyJob:
    """One frame for a heavy detector: the frame, its ``context``, the camera's pose in the map
    ``map_from_camera`` (4, 4) and its ``camera_covariance`` (6, 6) at that frame, and
    ``frame_index`` (the service's count of processed frames when it was submitted)."""

    frame: RgbdFrame
    context: FrameContext
    map_from_camera: np.ndarray
    camera_covariance: np.ndarray
    frame_index: int


@dataclass(frozen=True)
class HeavyResult:
    """The detections of one job (optical frame of ``job.frame``), the CPU-side ``seconds`` it
    took, and ``error`` if the detector raised (then ``detections`` is empty)."""

    job: HeavyJob
    detections: list[Detection]
    seconds: float
    error: str | None = None


class DetectorWorker:
    """A thread running ``detector`` on one :class:`HeavyJob` at a time.

    ``submit`` only when not :attr:`busy`; a job stays *busy* until its result is collected by
    ``poll`` or ``wait``. ``nice``: added to the thread's scheduling niceness (Linux: per thread)."""

    def __init__(self, name: str, detector: Detector, nice: int = 5) -> None:
        self.name = name
        self.detector = detector
        self.nice = nice
        self._lock = threading.Condition()
        self._job: HeavyJob | None = None
        self._result: HeavyResult | None = None
        self._stop = False
        self.jobs_done = 0
        self.seconds = 0.0
        self._thread = threading.Thread(target=self._run, name=f"vision-{name}", daemon=True)
        self._thread.start()

    @property
    def busy(self) -> bool:
        """A job was submitted and its result not collected yet."""
        with self._lock:
            return self._job is not None or self._result is not None

    @property
    def pending(self) -> HeavyJob | None:
        """The job submitted and not collected (running or done), if any."""
        with self._lock:
            return self._job if self._job is not None else (self._result.job if self._result else None)

    def submit(self, job: HeavyJob) -> None:
        with self._lock:
            if self._job is not None or self._result is not None:
                raise RuntimeError(f"detector {self.name} is busy; collect its result before submitting")
            self._job = job
            self._lock.notify_all()

    def poll(self) -> HeavyResult | None:
        """The finished result, if there is one (then the worker is free again)."""
        with self._lock:
            result, self._result = self._result, None
            return result

    def wait(self, timeout_s: float | None = None) -> HeavyResult | None:
        """Block until the submitted job is done and return its result (``None``: nothing submitted,
        or the timeout passed)."""
        with self._lock:
            if self._job is None and self._result is None:
                return None
            self._lock.wait_for(lambda: self._result is not None or self._stop, timeout_s)
            result, self._result = self._result, None
            return result

    def close(self) -> None:
        with self._lock:
            self._stop = True
            self._lock.notify_all()
        self._thread.join(timeout=5.0)

    def _run(self) -> None:
        try:
            tid = threading.get_native_id()
            os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + self.nice)
        except (OSError, AttributeError):  # not Linux, or not allowed: run at the same priority
            pass
        while True:
            with self._lock:
                self._lock.wait_for(lambda: self._job is not None or self._stop)
                if self._stop:
                    return
                job = self._job
            assert job is not None
            started = time.perf_counter()
            frame = job.frame
            try:
                found = self.detector(frame.rgb, frame.depth, frame.intrinsics, job.context)
                result = HeavyResult(job, found, time.perf_counter() - started)
            except Exception as exc:  # a detector's bug must not stop the thread or the service
                log.exception("detector %s failed on the frame at %.3f s", self.name, frame.stamp_ns * 1e-9)
                result = HeavyResult(job, [], time.perf_counter() - started, f"{type(exc).__name__}: {exc}")
            with self._lock:
                self.jobs_done += 1
                self.seconds += result.seconds
                self._job, self._result = None, result
                self._lock.notify_all()
