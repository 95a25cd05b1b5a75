"""Where to compress the head camera's frames: CPU per frame of each step, both ways.

On the same seeded 640x480 frames (``MarkerScene`` views of the room with the camera noise
model on, as ``surrogate camera`` publishes them) this times, per frame pair (colour + depth),
the CPU (``time.process_time``, one thread) of every step a frame goes through in the demo
stack, in the two designs and today's:

- ``raw`` (before): the camera publishes ``RawImage`` rgb8 + 32FC1 (2.46 MB of JSON per pair),
  the recorder writes it as it is;
- ``recorder`` (compress in the recorder): the camera publishes raw; the recorder validates it,
  then encodes JPEG + 16-bit PNG and the ``CompressedImage`` JSON;
- ``camera`` (compress in the camera, chosen): the camera encodes; everyone receives
  ``CompressedImage`` (~0.36 MB of JSON per pair) and decodes JPEG / PNG where it needs pixels.

Steps: ``publish`` (the camera: build the messages and their JSON), ``validate`` (what every
subscriber's bus does to a payload: ``services.codec.decode``), ``pixels`` (vision and the ui
turning a message into arrays), ``transcode`` (the recorder re-encoding), ``chunk_zstd`` (the
recorder's chunk compression at level 1 on the JSON it writes). The figures per design add these
up for the demo stack's consumers (vision: rgb + depth; ui: rgb; recorder: both) into CPU ms
per frame pair and % of one core at 15 Hz, and give the bytes each pair puts through the router
(one copy in, one out per subscriber). Medians over frames and repeats.

What it does not time: the router's copying and the kernel's (both grow with the bytes on the
wire, ~7x fewer with the camera compressing), measured end to end by ``benchmarks/stack_rtf.py``.

    python benchmarks/frame_compression.py [--frames 6] [--repeats 5] [--json PATH]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from _bus_harness import RESULTS, table, write_json

RATE_HZ = 15.0
CONSUMERS = {"vision": ("rgb", "depth"), "ui": ("rgb",), "recorder": ("rgb", "depth")}


def cpu_ms(fn: Callable[[], object], repeats: int) -> float:
    """Median CPU ms of ``fn`` over ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        start = time.process_time()
        fn()
        times.append((time.process_time() - start) * 1e3)
    return statistics.median(times)


def time_frame(i: int, rgb: np.ndarray, depth: np.ndarray, repeats: int) -> tuple[dict[str, float], int, int]:
    """CPU ms of every step on one frame pair, and its JSON bytes raw and compressed."""
    import zstandard

    from schemas.base import Header
    from schemas.foxglove import RawImage
    from schemas.registry import topic
    from services.codec import decode
    from services.image_codec import compressed_depth, compressed_rgb, decode_depth_m, decode_rgb

    keys = {part: topic(f"sim/camera/{part}").key() for part in ("rgb", "depth")}
    zstd = zstandard.ZstdCompressor(level=1)
    header = Header(stamp_ns=(i + 1) * 66_666_667, frame_id="head_camera_optical", seq=i)
    h, w = depth.shape

    def publish_raw() -> dict[str, bytes]:
        fields = RawImage.stamp_fields(header)
        colour = RawImage(**fields, width=w, height=h, encoding="rgb8", step=3 * w, data=rgb.tobytes())
        metric = RawImage(**fields, width=w, height=h, encoding="32FC1", step=4 * w, data=depth.astype("<f4").tobytes())
        return {"rgb": colour.model_dump_json().encode(), "depth": metric.model_dump_json().encode()}

    def publish_compressed() -> dict[str, bytes]:
        return {
            "rgb": compressed_rgb(header, rgb).model_dump_json().encode(),
            "depth": compressed_depth(header, depth).model_dump_json().encode(),
        }

    raw, compressed = publish_raw(), publish_compressed()
    decoded_raw = {part: RawImage.model_validate_json(raw[part]) for part in raw}
    decoded_compressed = {part: decode(keys[part], compressed[part], "surrogate").message for part in compressed}

    def pixels_raw(part: str) -> object:
        message = decoded_raw[part]
        assert isinstance(message, RawImage)
        return decode_rgb(message) if part == "rgb" else decode_depth_m(message)

    def pixels_compressed(part: str) -> object:
        message = decoded_compressed[part]
        return decode_rgb(message) if part == "rgb" else decode_depth_m(message)  # type: ignore[arg-type]

    def transcode() -> object:
        colour, metric = decoded_raw["rgb"], decoded_raw["depth"]
        assert isinstance(colour, RawImage) and isinstance(metric, RawImage)
        return (
            compressed_rgb(header, decode_rgb(colour)).model_dump_json(),
            compressed_depth(header, decode_depth_m(metric)).model_dump_json(),
        )

    row = {
        "publish_raw": cpu_ms(publish_raw, repeats),
        "publish_compressed": cpu_ms(publish_compressed, repeats),
        "transcode": cpu_ms(transcode, repeats),
    }
    for part in ("rgb", "depth"):
        # what the bus did with a raw frame before (codec.decode = the model's validate_json)
        row[f"validate_raw_{part}"] = cpu_ms(lambda p=part: RawImage.model_validate_json(raw[p]), repeats)  # type: ignore[misc]
        row[f"validate_compressed_{part}"] = cpu_ms(
            lambda p=part: decode(keys[p], compressed[p], "surrogate"),  # type: ignore[misc]
            repeats,
        )
        row[f"pixels_raw_{part}"] = cpu_ms(lambda p=part: pixels_raw(p), repeats)  # type: ignore[misc]
        row[f"pixels_compressed_{part}"] = cpu_ms(lambda p=part: pixels_compressed(p), repeats)  # type: ignore[misc]
    row["chunk_zstd_raw"] = cpu_ms(lambda: [zstd.compress(v) for v in raw.values()], repeats)
    row["chunk_zstd_compressed"] = cpu_ms(lambda: [zstd.compress(v) for v in compressed.values()], repeats)
    return row, sum(map(len, raw.values())), sum(map(len, compressed.values()))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=6, help="seeded views")
    parser.add_argument("--repeats", type=int, default=5, help="timings per step and frame")
    parser.add_argument("--json", type=Path, default=RESULTS / "frame_compression.json")
    args = parser.parse_args(argv)

    import cv2
    import numpy as np
    from camera_noise import render_frames

    from services.camera.noise import apply_camera_noise
    from services.camera.noise_config import CameraNoiseConfig

    cv2.setNumThreads(1)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "frames.npz"
        render_frames(path, args.frames, 0)
        data = np.load(path)
        k = data["camera_matrix"]
        frames = [
            apply_camera_noise(rgb, depth, k, (i + 1) * 66_666_667, CameraNoiseConfig(seed=0), None)
            for i, (rgb, depth) in enumerate(zip(data["rgb"], data["depth"], strict=True))
        ]
    per_frame: list[dict[str, float]] = []
    sizes: dict[str, list[int]] = {"raw": [], "compressed": []}
    for i, (rgb, depth) in enumerate(frames):
        row, raw_bytes, compressed_bytes = time_frame(i, rgb, depth, args.repeats)
        per_frame.append(row)
        sizes["raw"].append(raw_bytes)
        sizes["compressed"].append(compressed_bytes)
    step = {name: round(statistics.median(r[name] for r in per_frame), 2) for name in per_frame[0]}

    def consumers(kind: str) -> float:
        total = 0.0
        for name, parts in CONSUMERS.items():
            for part in parts:
                total += step[f"validate_{kind}_{part}"]
                if name != "recorder":
                    total += step[f"pixels_{kind}_{part}"]
        return total

    designs = {
        "raw": step["publish_raw"] + consumers("raw") + step["chunk_zstd_raw"],
        "recorder": step["publish_raw"] + consumers("raw") + step["transcode"] + step["chunk_zstd_compressed"],
        "camera": step["publish_compressed"] + consumers("compressed") + step["chunk_zstd_compressed"],
    }
    wire_bytes = {
        "raw": statistics.median(sizes["raw"]),
        "recorder": statistics.median(sizes["raw"]),
        "camera": statistics.median(sizes["compressed"]),
    }
    subscribers = len(CONSUMERS)
    figures: dict[str, object] = {
        "frames": args.frames,
        "repeats": args.repeats,
        "rate_hz": RATE_HZ,
        "step_cpu_ms": step,
        "cpu_ms_per_frame_pair": {d: round(v, 1) for d, v in designs.items()},
        "cpu_percent_of_a_core_at_15hz": {d: round(v * RATE_HZ / 10, 1) for d, v in designs.items()},
        "json_bytes_per_frame_pair": wire_bytes,
        "router_mb_per_s_at_15hz": {d: round(b * (1 + subscribers) * RATE_HZ / 1e6, 1) for d, b in wire_bytes.items()},
        "ratio_camera_to_recorder_cpu": round(designs["camera"] / designs["recorder"], 3),
        "load_average_1min": os.getloadavg()[0],
    }
    print(table([[name, f"{v:.2f}"] for name, v in step.items()], ["step", "CPU ms (median)"]))
    print()
    print(
        table(
            [
                [d, f"{designs[d]:.1f}", f"{designs[d] * RATE_HZ / 10:.1f}", f"{wire_bytes[d] / 1e6:.2f}"]
                for d in designs
            ],
            ["design", "CPU ms / pair", "% core at 15 Hz", "MB JSON / pair"],
        )
    )
    write_json(figures, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
