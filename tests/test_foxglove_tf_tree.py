"""The transform tree in a real short recording (sim, camera and vision in lockstep, recorded by
the recorder, read back with the official MCAP reader): every frame a message names resolves to
the root ``world`` through the recorded ``sim/tf``, every link of the iCub's URDF is in it, and
the tree composes to the ground-truth poses."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from schemas.foxglove import FrameTransforms, PoseInFrame
from services.experiments.harness import RunContext, RunSpec, read_recording, run_stack, service
from sim.icub import urdf_path

pytestmark = pytest.mark.slow
SIM_SECONDS = 1.5


def _quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


class Tree:
    """The latest transform of each child frame seen so far (one parent per frame, as tf)."""

    def __init__(self) -> None:
        self.parent: dict[str, tuple[str, np.ndarray, np.ndarray]] = {}

    def add(self, message: FrameTransforms) -> None:
        for t in message.transforms:
            if t.child_frame_id in self.parent:
                assert self.parent[t.child_frame_id][0] == t.parent_frame_id, f"{t.child_frame_id} has two parents"
            r = t.rotation
            self.parent[t.child_frame_id] = (
                t.parent_frame_id,
                t.translation.to_list(),
                _quat_matrix(r.x, r.y, r.z, r.w),
            )

    def to_root(self, frame: str) -> tuple[str, np.ndarray, np.ndarray]:
        """(root, position, rotation) of ``frame`` in the root of its tree."""
        position, rotation, seen = np.zeros(3), np.eye(3), set()
        while frame in self.parent:
            assert frame not in seen, f"a cycle through {frame}"
            seen.add(frame)
            parent, p, r = self.parent[frame]
            position, rotation, frame = r @ position + p, r @ rotation, parent
        return frame, position, rotation


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    sim = service(
        "surrogate", "sim", "--lockstep", "--lockstep-wait-for", "camera,vision", "--rtf", "0",
        "--base-mode", "planar", "--duration-s", str(SIM_SECONDS),
        depends_on=("router", "recorder", "camera", "vision"),
    )  # fmt: skip
    spec = RunSpec(
        name="tf_tree",
        services={"camera": service("surrogate", "camera"), "vision": service("surrogate", "vision"), "sim": sim},
        out_dir=tmp_path_factory.mktemp("tf_tree"),
        may_exit=("sim",),
        wall_timeout_s=600,
    )

    def sim_done(ctx: RunContext) -> bool:
        return ctx.exited("sim") == 0

    yield run_stack(spec, sim_done).recording


def test_every_named_frame_resolves_to_world_and_every_urdf_link_is_in_the_recorded_tree(recording: Path) -> None:
    tree, named = Tree(), defaultdict[str, set[str]](set)
    for item in read_recording(recording):
        message = item.message
        if isinstance(message, FrameTransforms):
            tree.add(message)
        frame = getattr(getattr(message, "header", None), "frame_id", "")
        if frame:
            named[frame].add(item.topic)
    for must in ("head_camera_optical", "world", "base", "l_hand", "r_hand"):
        assert must in named, f"no message names {must!r} (saw {sorted(named)})"
    assert "vision/detections" in named["head_camera_optical"], "the recording holds no detections"
    assert "truth/{entity}" in named["world"] and "vision/camera_pose" in named["map"]
    for frame, topics in named.items():
        root, _, _ = tree.to_root(frame)
        assert root == "world", f"{frame!r} (named by {sorted(topics)}) does not resolve to world, but to {root!r}"
    links = {str(link.get("name")) for link in ET.parse(urdf_path()).getroot().findall("link")}
    missing = links - set(tree.parent)
    assert not missing, f"{len(missing)} URDF links never appear in sim/tf: {sorted(missing)[:10]}"


def test_the_tree_composes_to_the_ground_truth(recording: Path) -> None:
    tree = Tree()
    checked = 0
    latest_tf_stamp = -1
    for item in read_recording(recording, {"sim/tf", "truth/{entity}"}):
        message = item.message
        if isinstance(message, FrameTransforms):
            tree.add(message)
            latest_tf_stamp = message.header.stamp_ns
        elif isinstance(message, PoseInFrame) and message.header.stamp_ns == latest_tf_stamp:
            frame = {"camera": "head_camera_optical", "base": "base", "hand_left": "l_palm"}.get(str(item.param))
            if frame is None:
                continue
            root, position, rotation = tree.to_root(frame)
            assert root == "world"
            expected = message.pose.position.to_list()
            assert np.allclose(position, expected, atol=1e-6), f"{frame}: tree {position}, truth {expected}"
            o = message.pose.orientation
            assert np.allclose(rotation, _quat_matrix(o.x, o.y, o.z, o.w), atol=1e-6)
            checked += 1
    assert checked >= 20, f"only {checked} ground-truth poses checked against the tree"
