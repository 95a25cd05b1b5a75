"""The URDF and meshes over HTTP (what a recording opened in Foxglove draws the robot from), the
committed layout (generated, its topics in the registry, its URDF the served one)."""

from __future__ import annotations

import json
import re
import urllib.error
import urllib.request
import xml.etree.ElementTree as ET
from collections.abc import Iterator

import pytest
from conftest import REPO

from schemas.registry import topic_for_key
from services.foxglove.assets import AssetServer, PackageFiles, http_url
from services.foxglove.layout import ASSETS_PORT, LAYOUT_PATH, layout_json
from sim.icub import urdf_path


@pytest.fixture(scope="module")
def assets() -> Iterator[AssetServer]:
    server = AssetServer(PackageFiles(), "127.0.0.1", 0).start()
    yield server
    server.stop()


def _get(url: str) -> tuple[int, dict[str, str], bytes]:
    try:
        with urllib.request.urlopen(url, timeout=10) as reply:
            return reply.status, dict(reply.headers), reply.read()
    except urllib.error.HTTPError as exc:
        return exc.code, dict(exc.headers), exc.read()


def test_the_urdf_is_served_with_every_mesh_resolvable_over_http(assets: AssetServer) -> None:
    status, headers, body = _get(http_url("127.0.0.1", assets.port))
    assert status == 200 and headers["Access-Control-Allow-Origin"] == "*"
    robot = ET.fromstring(body)
    assert {link.get("name") for link in robot.findall("link")} == {
        link.get("name") for link in ET.parse(urdf_path()).getroot().findall("link")
    }
    meshes = {m.get("filename") for m in robot.iter("mesh")}
    assert meshes and all(str(m).startswith(f"http://127.0.0.1:{assets.port}/iCub/") for m in meshes)
    status, _, stl = _get(sorted(str(m) for m in meshes)[0])
    assert status == 200 and len(stl) > 1000


def test_paths_outside_the_package_are_refused(assets: AssetServer) -> None:
    for path in ("/iCub/../../../../etc/passwd", "/iCub/%2e%2e/%2e%2e/etc/passwd", "/etc/passwd", "/iCub/nothing.stl"):
        status, _, _ = _get(f"http://127.0.0.1:{assets.port}{path}")
        assert status == 404, path
    files = PackageFiles()
    assert files.fetch_asset("package://iCub/../../bin/python") is None
    assert files.fetch_asset("file:///etc/passwd") is None


def test_the_committed_layout_is_the_generated_one_and_names_registered_keys() -> None:
    committed = (REPO / LAYOUT_PATH).read_text()
    assert committed == layout_json(), "stale layout: run `surrogate foxglove layout`"
    text = json.dumps(json.loads(committed))
    keys = set(re.findall(r'"(surrogate/[a-z0-9_/]+)', text)) | set(re.findall(r"(surrogate/[a-z0-9_/]+)\.", text))
    shown = {"ui/view", "sim/camera/rgb", "sim/camera/depth", "bci/scores", "sim/joint_states", "sim/odom"}
    assert {f"surrogate/{k}" for k in shown} <= keys
    for key in keys:
        topic_for_key(key)  # raises for a key outside the registry
    assert http_url("localhost", ASSETS_PORT) in text
