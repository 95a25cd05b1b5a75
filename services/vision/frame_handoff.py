"""A frame handed to a heavy detector's process through shared memory, not through its pipe.

Why: pickling the frame (~2.1 MB at 640x480) into the pipe blocks the frame loop until the
child has read it all, 64 KB at a time; the child is niced, so on loaded cores it may wait
seconds to be scheduled, and the frame loop waits with it (a priority inversion). Measured
beside the sim and the camera at load ~32: 423 ms of wall clock per processed frame against
~97 ms of CPU, with frames then skipped for want of odometry history. Here the parent copies
the pixels into a block of shared memory (one per worker, reused; ~0.3 ms) and sends only a
small header, which fits the pipe's buffer, so ``send`` never waits for the child.

The parent writes a worker's block only while that worker is free (it has sent the result of
the previous frame), so the child never reads a half-written frame.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from multiprocessing import resource_tracker, shared_memory

import numpy as np

from services.sim.camera import Intrinsics


@dataclass(frozen=True)
class FrameHeader:
    """What goes through the pipe: the block's name and where each image lies in it."""

    block: str
    stamp_ns: int
    rgb_shape: tuple[int, ...]
    depth_shape: tuple[int, ...]
    intrinsics: Intrinsics


class FrameSender:
    """The parent's side: one shared block, grown when a frame does not fit."""

    def __init__(self) -> None:
        self._block: shared_memory.SharedMemory | None = None

    def put(self, stamp_ns: int, rgb: np.ndarray, depth: np.ndarray, intrinsics: Intrinsics) -> FrameHeader:
        rgb = np.ascontiguousarray(rgb, np.uint8)
        depth = np.ascontiguousarray(depth, np.float32)
        size = rgb.nbytes + depth.nbytes
        if self._block is None or self._block.size < size:
            self.close()
            self._block = shared_memory.SharedMemory(create=True, size=size)
        buffer = self._block.buf
        assert buffer is not None  # open until close()
        np.frombuffer(buffer, np.uint8, rgb.nbytes)[:] = rgb.reshape(-1)
        np.frombuffer(buffer, np.float32, depth.size, offset=rgb.nbytes)[:] = depth.reshape(-1)
        return FrameHeader(self._block.name, stamp_ns, rgb.shape, depth.shape, intrinsics)

    def close(self) -> None:
        if self._block is not None:
            with contextlib.suppress(OSError):
                self._block.close()
                self._block.unlink()
            self._block = None


class FrameReceiver:
    """The child's side: attaches to the parent's block (kept open while its name stays)."""

    def __init__(self) -> None:
        self._block: shared_memory.SharedMemory | None = None

    def get(self, header: FrameHeader) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the frame's rgb (H, W, 3) uint8 and depth (H, W) float32 [m]."""
        if self._block is None or self._block.name != header.block:
            self.close()
            self._block = shared_memory.SharedMemory(name=header.block)
            # the parent owns the block: without this the child's exit would unlink it
            with contextlib.suppress(KeyError, ValueError):
                resource_tracker.unregister(self._block._name, "shared_memory")  # type: ignore[attr-defined]
        rgb_bytes = int(np.prod(header.rgb_shape))
        buffer = self._block.buf
        assert buffer is not None  # open until close()
        rgb = np.frombuffer(buffer, np.uint8, rgb_bytes).reshape(header.rgb_shape).copy()
        depth = np.frombuffer(buffer, np.float32, int(np.prod(header.depth_shape)), offset=rgb_bytes)
        return rgb, depth.reshape(header.depth_shape).copy()

    def close(self) -> None:
        if self._block is not None:
            with contextlib.suppress(OSError):
                self._block.close()
            self._block = None
