"""When the service hands frames to its heavy detectors and takes their results back.

One :class:`~.detector_worker.DetectorWorker` per heavy detector. :meth:`HeavyDetectors.collect`
takes the finished results: in real time whatever has finished (:meth:`~.DetectorWorker.poll`);
in lockstep the result of a frame exactly ``latency_frames`` processed frames after it, waiting
for it if need be (:meth:`~.DetectorWorker.wait`), so that the same frames give the same
results, published in the same frames, however fast the machine is. :meth:`HeavyDetectors.submit`
then gives the current frame to every free worker (the *latest* policy: a busy detector skips the
frames that arrive while it works). The newest measurements of each detector are kept
(:attr:`HeavyDetectors.latest`) for the service to carry into later frames (:mod:`.carried`).
"""

from __future__ import annotations

import logging

from services.vision.carried import Measurement
from services.vision.detector_worker import DetectorWorker, HeavyJob, HeavyResult
from services.vision.detectors import Detector

log = logging.getLogger("surrogate.vision")


class HeavyDetectors:
    """``detectors``: ``(name, detector)`` pairs, each given a worker thread niced by ``nice``."""

    def __init__(self, detectors: list[tuple[str, Detector]], latency_frames: int = 3, nice: int = 5) -> None:
        if latency_frames < 1:
            raise ValueError(f"latency_frames must be >= 1, got {latency_frames}")
        self.latency_frames = latency_frames
        self.workers = [DetectorWorker(name, detector, nice) for name, detector in detectors]
        self.latest: dict[str, list[Measurement]] = {}
        """Per detector name, the measurements of its newest result (empty: it found nothing)."""
        self.failures = 0

    @property
    def names(self) -> list[str]:
        return [w.name for w in self.workers]

    def collect(self, frame_index: int, lockstep: bool) -> list[tuple[str, HeavyResult]]:
        """The results to take in at processed frame ``frame_index``, by detector name."""
        results: list[tuple[str, HeavyResult]] = []
        for worker in self.workers:
            job = worker.pending
            if job is None:
                continue
            if lockstep:
                if frame_index - job.frame_index < self.latency_frames:
                    continue
                result = worker.wait()
            else:
                result = worker.poll()
            if result is None:
                continue
            if result.error is not None:
                self.failures += 1
            results.append((worker.name, result))
        return results

    def submit(self, job: HeavyJob) -> list[str]:
        """Give ``job`` to every free worker; the names of those that took it."""
        taken = []
        for worker in self.workers:
            if not worker.busy:
                worker.submit(job)
                taken.append(worker.name)
        return taken

    def close(self) -> None:
        for worker in self.workers:
            worker.close()

    def summary(self) -> dict[str, str]:
        """Per detector: frames done and mean seconds each (for the service's closing log line)."""
        return {
            w.name: f"{w.jobs_done} frames, {1000 * w.seconds / w.jobs_done:.0f} ms each" if w.jobs_done else "0 frames"
            for w in self.workers
        }
