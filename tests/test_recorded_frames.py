"""Camera frames through a real router into a real recorder process and back with the official
MCAP reader: depth comes back equal to what was published, to the millimetre; ``--decimate``
keeps colour, depth and calibration on the same instants; the channels carry Foxglove's
``foxglove.CompressedImage`` schema."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
from conftest import REPO, surrogate_command
from mcap.reader import make_reader

from schemas.base import Header
from schemas.foxglove import CameraCalibration, CompressedImage
from services.bus import open_bus
from services.camera.noise import apply_camera_noise
from services.camera.noise_config import CameraNoiseConfig
from services.config import BusConfig
from services.image_codec import compressed_depth, compressed_rgb, decode_depth_m, decode_depth_mm, depth_to_mm

FRAMES = 15
PERIOD_NS = 66_666_667  # 15 Hz of sim time
W, H = 320, 240  # half the camera's size: the codec does not care, the noise model is 4x faster
K = np.array([[277.0, 0.0, 159.5], [0.0, 277.0, 119.5], [0.0, 0.0, 1.0]])


def scene(index: int) -> tuple[np.ndarray, np.ndarray]:
    """A textured view of a slanted wall, through the camera's noise model (seeded)."""
    yy, xx = np.mgrid[0:H, 0:W]
    rgb = np.stack([(xx + 7 * index) % 256, yy % 256, (xx // 8 + yy // 8) % 2 * 200], -1).astype(np.uint8)
    depth = (0.8 + 0.004 * xx + 0.002 * yy + 0.01 * index).astype(np.float32)
    return apply_camera_noise(rgb, depth, K, (index + 1) * PERIOD_NS, CameraNoiseConfig(seed=3), None)


def test_recorded_depth_equals_the_published_depth_to_the_millimetre(
    tmp_path: Path, router: BusConfig, bus_env: dict[str, str]
) -> None:
    out = tmp_path / "frames.mcap"
    recorder = subprocess.Popen(
        surrogate_command("record", "--out", str(out), "--decimate", "sim/camera/*=5"),
        cwd=REPO,
        env={**bus_env, "SURROGATE_LOG": "INFO"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    published: dict[int, np.ndarray] = {}
    payloads: dict[tuple[str, int], bytes] = {}
    try:
        with open_bus(BusConfig(connect=router.connect, block_latest=True)) as bus:  # every frame reaches it
            deadline = time.monotonic() + 20
            while "recorder" not in bus.alive_services(timeout=0.5):
                assert time.monotonic() < deadline and recorder.poll() is None, "the recorder did not come up"
            pubs = {part: bus.publisher(f"sim/camera/{part}") for part in ("rgb", "depth", "info")}
            for i in range(FRAMES):
                stamp = i * PERIOD_NS
                rgb, depth = scene(i)
                published[stamp] = depth
                messages = {
                    "rgb": compressed_rgb(pubs["rgb"].header(stamp, "head_camera_optical"), rgb),
                    "depth": compressed_depth(pubs["depth"].header(stamp, "head_camera_optical"), depth),
                    "info": CameraCalibration(
                        **CameraCalibration.stamp_fields(Header(stamp_ns=stamp, frame_id="head_camera_optical")),
                        width=W,
                        height=H,
                        K=K.ravel().tolist(),
                        P=[277.0, 0.0, 159.5, 0.0, 0.0, 277.0, 119.5, 0.0, 0.0, 0.0, 1.0, 0.0],
                    ),
                }
                for part, message in messages.items():
                    pubs[part].publish(message)
                    payloads[(part, stamp)] = message.model_dump_json().encode()
            time.sleep(1.5)  # the recorder flushes every 0.5 s
        recorder.send_signal(signal.SIGINT)
        _, stderr = recorder.communicate(timeout=60)
    finally:
        if recorder.poll() is None:
            recorder.kill()
            recorder.wait()
    assert recorder.returncode == 0, stderr

    kept: dict[str, list[int]] = {"rgb": [], "depth": [], "info": []}
    with open(out, "rb") as stream:
        reader = make_reader(stream)
        for schema, channel, message in reader.iter_messages():
            part = channel.topic.rsplit("/", 1)[-1]
            if not channel.topic.startswith("surrogate/sim/camera/"):
                continue
            kept[part].append(message.publish_time)
            assert schema is not None
            assert schema.name == ("foxglove.CameraCalibration" if part == "info" else "foxglove.CompressedImage")
            assert message.data == payloads[(part, message.publish_time)]  # the published bytes, unchanged
            if part == "depth":
                image = CompressedImage.model_validate_json(message.data)
                depth = published[message.publish_time]
                assert np.array_equal(decode_depth_mm(image), depth_to_mm(depth))
                valid = depth > 0
                assert np.abs(decode_depth_m(image)[valid] - depth[valid]).max() <= 0.0005 + 1e-6
        summary = {m.name: m.metadata for m in reader.iter_metadata()}["surrogate.recording_summary"]
    five_hz = [i * PERIOD_NS for i in range(0, FRAMES, 3)]
    assert kept == {"rgb": five_hz, "depth": five_hz, "info": five_hz}  # the same instants: whole frames
    decimated = json.loads(summary["decimated_per_key"])
    assert decimated == {f"surrogate/sim/camera/{p}": FRAMES - len(five_hz) for p in ("depth", "info", "rgb")}
    assert "messages left out by --decimate" in stderr and "MB/min" in stderr
