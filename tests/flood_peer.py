"""Helper program for tests/test_recorder_bound.py (not a test module): floods the bus with camera
frames (a ``latest`` key) interleaved with base velocity commands (a ``lossless`` key).

  python tests/flood_peer.py --images N --commands-per-image K [--width W --height H] [--rate-mb-s R]
      [--noise-fraction F]

Payloads are built before the first send, so the flood runs at the speed of the bus, or with
``--rate-mb-s`` at that many MB (10⁶ bytes) of frames per second (each frame sent on its own
schedule from the first; a late frame goes at once, so a slowed sender catches up). A frame is a
repeating byte pattern whose first ``--noise-fraction`` is random, like a sensor's noise: it sets
how hard the frames are for the recorder's compressor (zstd 19: ~30 MB/s with no noise, ~6 MB/s
with 10 %, measured in-process at load 15). Every put
uses congestion control BLOCK (the bus's default) and the session lingers before it closes, so
nothing is lost before the recorder. Prints
one JSON line at the end: ``{"sent": {key: count}}``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import sys
import time

from schemas.base import Header
from schemas.foxglove import CompressedImage
from schemas.registry import topic
from schemas.robot import BaseVelocity
from services.bus import open_bus
from services.codec import encode
from services.config import BusConfig

LINGER_S = 2.0


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--images", type=int, required=True)
    parser.add_argument("--commands-per-image", type=int, required=True)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--rate-mb-s", type=float, default=0.0, help="frames' pace [MB/s]; 0: as fast as the bus")
    parser.add_argument(
        "--noise-fraction", type=float, default=0.0, help="leading fraction of each frame's bytes that is random"
    )
    args = parser.parse_args(argv)
    # every frame must reach the recorder, so its own counts can be checked: publish latest keys blocking
    with open_bus(BusConfig(connect=(os.environ["SURROGATE_CONNECT"],), block_latest=True)) as bus:
        rgb, command = topic("sim/camera/rgb"), topic("cmd/base_velocity")
        rgb_key, command_key = rgb.key(bus.namespace), command.key(bus.namespace)
        size = args.width * args.height * 3
        pattern = (bytes(range(256)) * (size // 256 + 1))[:size]
        noisy = round(args.noise_fraction * size)
        rng = random.Random(0)  # a fresh draw per frame: no frame repeats another for the compressor
        step = args.width * 3
        images = [
            encode(
                rgb,
                rgb_key,
                CompressedImage(  # the size of a raw frame: the recorder's bound is what is tested
                    **CompressedImage.stamp_fields(Header(stamp_ns=i * 66_000_000, frame_id="camera_optical", seq=i)),
                    format="jpeg",
                    data=rng.randbytes(noisy) + pattern[noisy : step * args.height],
                ),
            )
            for i in range(args.images)
        ]
        commands = [
            encode(
                command,
                command_key,
                BaseVelocity(header=Header(stamp_ns=j, seq=j), linear_mps=1e-4 * j, angular_radps=0.0),
            )
            for j in range(args.images * args.commands_per_image)
        ]
        sent = {rgb_key: 0, command_key: 0}
        start = time.monotonic()
        for i, image in enumerate(images):
            if args.rate_mb_s > 0:
                time.sleep(max(0.0, start + i * len(image) / (args.rate_mb_s * 1e6) - time.monotonic()))
            bus.put_raw(rgb_key, image, rgb)
            sent[rgb_key] += 1
            for payload in commands[i * args.commands_per_image : (i + 1) * args.commands_per_image]:
                bus.put_raw(command_key, payload, command)
                sent[command_key] += 1
        # closing a session drops what its transmission queues still hold (the low-priority
        # frames last): stay until it has gone out
        time.sleep(LINGER_S)
        print(json.dumps({"sent": sent}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
