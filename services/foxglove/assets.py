"""The iCub's URDF and meshes for Foxglove's URDF layer, from the installed ``icub-models``.

Two ways, the same files (nothing is copied into this repository):

- through the WebSocket (the protocol's ``fetchAsset``, the SDK's ``asset_handler``):
  ``package://iCub/<path>`` is ``<share>/iCub/<path>``;
- over HTTP (``http://HOST:8766/iCub/<path>``), so a *recording* opened in Foxglove draws the robot
  too: the URDF is served with its ``package://iCub/`` mesh references rewritten to this
  server's address, and every response allows any origin (the web app fetches from another one).

Only files under ``share/iCub`` are served; any other path is refused.
"""

from __future__ import annotations

import logging
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

from sim.icub import DEFAULT_ROBOT, urdf_path

PACKAGE = "iCub"
PACKAGE_PREFIX = f"package://{PACKAGE}/"
log = logging.getLogger("surrogate.foxglove")


def share_dir(robot: str = DEFAULT_ROBOT) -> Path:
    """``.../share/iCub`` of the installed ``icub-models``."""
    return urdf_path(robot).parents[2]


def urdf_relative_path(robot: str = DEFAULT_ROBOT) -> str:
    """The URDF's path inside the package: ``robots/<robot>/model.urdf``."""
    return urdf_path(robot).relative_to(share_dir(robot)).as_posix()


def package_url(robot: str = DEFAULT_ROBOT) -> str:
    return PACKAGE_PREFIX + urdf_relative_path(robot)


def http_url(host: str, port: int, robot: str = DEFAULT_ROBOT) -> str:
    return f"http://{host}:{port}/{PACKAGE}/{urdf_relative_path(robot)}"


class PackageFiles:
    """Reads files of the ``iCub`` package by their path inside it, refusing any path outside."""

    def __init__(self, robot: str = DEFAULT_ROBOT) -> None:
        self.root = share_dir(robot).resolve()
        self.requests = 0
        self.refused = 0

    def read(self, relative: str) -> bytes | None:
        """The file's bytes, or ``None`` if it does not exist or lies outside the package."""
        self.requests += 1
        path = (self.root / relative.lstrip("/")).resolve()
        if not path.is_relative_to(self.root) or not path.is_file():
            self.refused += 1
            log.warning("asset refused: %r is not a file of package %s (%s)", relative, PACKAGE, self.root)
            return None
        return path.read_bytes()

    def fetch_asset(self, uri: str) -> bytes | None:
        """The SDK's ``asset_handler``: ``package://iCub/<path>`` → bytes, anything else ``None``."""
        if not uri.startswith(PACKAGE_PREFIX):
            self.refused += 1
            log.warning("asset refused: %r is not a %s URI", uri, PACKAGE_PREFIX + "...")
            return None
        return self.read(uri[len(PACKAGE_PREFIX) :])


def rewrite_urdf(text: str, base_url: str) -> str:
    """A URDF whose ``package://iCub/`` references point at ``base_url`` (``http://host:port/iCub/``)."""
    return text.replace(PACKAGE_PREFIX, base_url)


class AssetServer:
    """The package over HTTP on ``host:port`` (a daemon thread); ``port`` 0 picks a free one."""

    def __init__(self, files: PackageFiles, host: str, port: int) -> None:
        self.files = files
        handler = _handler_for(files)
        self._server = ThreadingHTTPServer((host, port), handler)
        self._server.daemon_threads = True
        self.port = int(self._server.server_address[1])
        self._thread = threading.Thread(target=self._server.serve_forever, name="foxglove-assets", daemon=True)

    def start(self) -> AssetServer:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._server.shutdown()
        self._server.server_close()


def _handler_for(files: PackageFiles) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        server_version = "surrogate-foxglove-assets"

        def _cors(self) -> None:
            self.send_header("Access-Control-Allow-Origin", "*")
            self.send_header("Access-Control-Allow-Methods", "GET, OPTIONS")
            self.send_header("Access-Control-Allow-Headers", "*")
            self.send_header("Access-Control-Allow-Private-Network", "true")

        def do_OPTIONS(self) -> None:
            self.send_response(HTTPStatus.NO_CONTENT)
            self._cors()
            self.end_headers()

        def do_GET(self) -> None:
            prefix = f"/{PACKAGE}/"
            path = self.path.split("?", 1)[0]
            body = files.read(path[len(prefix) :]) if path.startswith(prefix) else None
            if body is None:
                self.send_error(HTTPStatus.NOT_FOUND, f"not a file of package {PACKAGE}: {path}")
                return
            content_type = "application/octet-stream"
            if path.endswith(".urdf"):
                host = self.headers.get("Host") or f"localhost:{getattr(self.server, 'server_port', 0)}"
                body = rewrite_urdf(body.decode(), f"http://{host}{prefix}").encode()
                content_type = "application/xml"
            elif path.endswith(".stl"):
                content_type = "model/stl"
            self.send_response(HTTPStatus.OK)
            self._cors()
            self.send_header("Content-Type", content_type)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, format: str, *args: object) -> None:
            log.debug("assets: " + format, *args)

    return Handler
