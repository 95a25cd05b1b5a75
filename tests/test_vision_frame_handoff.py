"""Frames to a heavy detector's process through shared memory: the child gets the parent's
pixels exactly, a larger frame grows the block, and ``send`` no longer carries the pixels (the
pipe message stays small enough for its buffer, so the frame loop never waits for the child)."""

from __future__ import annotations

import multiprocessing
import pickle
from multiprocessing.connection import Connection

import numpy as np

from services.sim.camera import Intrinsics
from services.vision.frame_handoff import FrameReceiver, FrameSender


def _echo_sums(conn: Connection) -> None:
    receiver = FrameReceiver()
    while (header := conn.recv()) is not None:
        rgb, depth = receiver.get(header)
        conn.send((rgb.shape, depth.shape, rgb.tobytes(), depth.tobytes()))
    receiver.close()


def _frame(rng: np.random.Generator, height: int, width: int) -> tuple[np.ndarray, np.ndarray, Intrinsics]:
    rgb = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    depth = rng.uniform(0.5, 4.0, (height, width)).astype(np.float32)
    return rgb, depth, Intrinsics(width, height, 500.0, 500.0, width / 2 - 0.5, height / 2 - 0.5)


def test_the_child_gets_the_parents_pixels_and_the_pipe_only_a_header() -> None:
    context = multiprocessing.get_context("spawn")
    parent, child = context.Pipe()
    process = context.Process(target=_echo_sums, args=(child,), daemon=True)
    process.start()
    sender = FrameSender()
    rng = np.random.default_rng(0)
    try:
        for stamp, (height, width) in enumerate([(480, 640), (480, 640), (600, 800), (240, 320)]):
            rgb, depth, intrinsics = _frame(rng, height, width)
            header = sender.put(stamp, rgb[:, ::-1], depth[::-1], intrinsics)  # views, not contiguous
            assert len(pickle.dumps(header)) < 4096  # far below the pipe's 64 KB buffer
            parent.send(header)
            assert parent.poll(60.0), "the child did not answer"
            rgb_shape, depth_shape, rgb_bytes, depth_bytes = parent.recv()
            assert rgb_shape == (height, width, 3) and depth_shape == (height, width)
            assert rgb_bytes == np.ascontiguousarray(rgb[:, ::-1]).tobytes()
            assert depth_bytes == np.ascontiguousarray(depth[::-1]).tobytes()
        parent.send(None)
        process.join(30.0)
        assert process.exitcode == 0
    finally:
        sender.close()
        if process.is_alive():
            process.terminate()
