"""A heavy detector in a process of its own: the same interface as the thread worker
(:class:`~.detector_worker.DetectorWorker`: ``busy``, ``pending``, ``submit``, ``poll``,
``wait``, ``close``), the detector built in the child by its registry name.

Why a process and not only a thread: measured beside the sim and the camera on this machine's
two loaded cores (``benchmarks/vision_rate.py``), heavy detectors on threads cut the frame loop
to 0.55 of 2.0 camera frames per second, against 2.45 of 3.35 with the markers alone. The
detectors' Python parts hold the GIL, and a niced thread that holds it but is not scheduled
stalls the frame loop (priority inversion); a process has its own GIL, and its niceness then
only lets everything else go first. A frame is pickled over a pipe (~2.1 MB at 640x480), a few
times a second at most: not through the pipe itself, which would block the frame loop until
the niced child has read it, but through shared memory (:mod:`.frame_handoff`).

The child is started with ``spawn`` (no copy of the parent's threads, Zenoh sessions or OpenMP
state), loads the detector's model files before the worker reports ready, and exits when the
parent closes the pipe, or at once when the service dies (``PR_SET_PDEATHSIG``: no orphan keeps
a core busy). A child that dies is reported as a failed result and started
again on the next submission.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import signal
import time
from multiprocessing.connection import Connection
from typing import Any

from services.vision.detector_worker import HeavyJob, HeavyResult
from services.vision.frame_handoff import FrameReceiver, FrameSender

log = logging.getLogger("surrogate.vision")


def _serve(name: str, nice: int, conn: Connection, parent_pid: int) -> None:
    from services.supervisor.orphan_guard import set_parent_death_signal

    set_parent_death_signal(signal.SIGKILL)  # nothing to clean up: die with the service
    if os.getppid() != parent_pid:  # the service died before the line above
        return
    with contextlib.suppress(OSError):
        os.nice(nice)
    os.environ.setdefault("MUJOCO_GL", "egl")
    from services.vision.detectors import DETECTORS

    detector: Any = DETECTORS[name].factory()
    prepare = getattr(detector, "prepare", None)
    if callable(prepare):
        prepare()
    conn.send("ready")
    frames = FrameReceiver()
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            frames.close()
            return
        header, context = message
        started, started_cpu = time.perf_counter(), time.process_time()
        try:
            rgb, depth = frames.get(header)
            found = detector(rgb, depth, header.intrinsics, context)
            error = None
        except Exception as exc:  # a detector's bug must not stop the worker
            logging.getLogger("surrogate.vision").exception("detector %s failed", name)
            found, error = [], f"{type(exc).__name__}: {exc}"
        try:
            conn.send((found, time.perf_counter() - started, time.process_time() - started_cpu, error))
        except OSError:  # the service has gone
            return


class ProcessDetectorWorker:
    """Detector ``name`` (a key of :data:`services.vision.detectors.DETECTORS`) in a child process
    niced by ``nice``; ``start_timeout_s`` bounds the start (model files loaded or built)."""

    def __init__(self, name: str, nice: int = 10, start_timeout_s: float = 600.0) -> None:
        self.name = name
        self.nice = nice
        self.start_timeout_s = start_timeout_s
        self.jobs_done = 0
        self.seconds = 0.0
        self.cpu_seconds = 0.0
        self._job: HeavyJob | None = None
        self._frames = FrameSender()
        self._launch()

    def _start(self) -> None:
        self._launch()
        self.await_ready()

    def _launch(self) -> None:
        context = multiprocessing.get_context("spawn")
        self._conn, child = context.Pipe()
        self._process = context.Process(
            target=_serve, args=(self.name, self.nice, child, os.getpid()), name=f"vision-{self.name}", daemon=True
        )
        self._process.start()
        child.close()
        self._ready = False

    def await_ready(self) -> None:
        """Block until the child has loaded its detector (several workers start side by side:
        launch them all, then await each); raises ``RuntimeError`` naming the detector if it
        exits or takes longer than ``start_timeout_s``."""
        if self._ready:
            return
        if not self._conn.poll(self.start_timeout_s):
            self._process.terminate()
            raise RuntimeError(f"detector {self.name}: its worker process did not start in {self.start_timeout_s:g} s")
        try:
            self._conn.recv()
        except EOFError:
            raise RuntimeError(
                f"detector {self.name}: its worker process exited while starting (exit code {self._process.exitcode})"
            ) from None
        self._ready = True

    @property
    def busy(self) -> bool:
        return self._job is not None

    @property
    def pending(self) -> HeavyJob | None:
        return self._job

    def submit(self, job: HeavyJob) -> None:
        if self._job is not None:
            raise RuntimeError(f"detector {self.name} is busy; collect its result before submitting")
        if not self._process.is_alive():
            log.warning(
                "detector %s: worker process had exited (code %s); starting it again", self.name, self._process.exitcode
            )
            self._start()
        self.await_ready()
        frame = job.frame
        self._conn.send((self._frames.put(frame.stamp_ns, frame.rgb, frame.depth, frame.intrinsics), job.context))
        self._job = job

    def poll(self) -> HeavyResult | None:
        return self._receive(0.0)

    def wait(self, timeout_s: float | None = None) -> HeavyResult | None:
        return self._receive(timeout_s)

    def _receive(self, timeout_s: float | None) -> HeavyResult | None:
        job = self._job
        if job is None:
            return None
        try:
            if not self._conn.poll(timeout_s):
                return None
            found, seconds, cpu_seconds, error = self._conn.recv()
        except (EOFError, OSError):
            self._job = None
            return HeavyResult(
                job, [], 0.0, f"the {self.name} worker process died (exit code {self._process.exitcode})"
            )
        self._job = None
        self.jobs_done += 1
        self.seconds += seconds
        self.cpu_seconds += cpu_seconds
        return HeavyResult(job, found, seconds, error)

    def close(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            self._conn.send(None)
        self._process.join(timeout=10.0)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(timeout=5.0)
        self._conn.close()
        self._frames.close()
