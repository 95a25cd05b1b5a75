"""``surrogate foxglove``: watch the live bus in Foxglove (desktop or web: *Open connection*,
``ws://localhost:8765``), with the layout ``compose/foxglove/surrogate-layout.json``.

Every key on the bus becomes a channel with its registered JSON Schema as soon as it carries a
sample; message time is the sim-time stamp; only channels a client subscribed to are forwarded;
a slow client keeps the newest messages and never slows the bus or another client. The iCub's
URDF and meshes are served through the WebSocket (``package://iCub/...``) and over HTTP
(``http://localhost:8766/iCub/...``, also for recordings). See docs/foxglove.md.

  surrogate foxglove                            # ws://127.0.0.1:8765, assets on :8766
  surrogate foxglove --host 0.0.0.0             # reachable from other machines
  surrogate foxglove assets                     # only the URDF/mesh server (to view a recording)
  surrogate foxglove layout --out layout.json   # write the layout (the committed one is generated so)
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import threading
from pathlib import Path

from services.bus_api import Bus
from services.foxglove.assets import AssetServer, PackageFiles, http_url
from services.foxglove.config import FoxgloveConfig
from services.foxglove.layout import LAYOUT_PATH, layout_json
from services.runtime import install_stop_signals, service_main

SERVICE = "foxglove"
log = logging.getLogger("surrogate.foxglove")


def run(bus: Bus, cfg: FoxgloveConfig, stop: threading.Event) -> None:
    import foxglove

    from services.foxglove.bridge import Bridge

    foxglove.set_log_level(logging.getLogger("surrogate").getEffectiveLevel())  # client (dis)connections
    lower_priority(cfg.nice)
    bridge = Bridge(bus, cfg)
    assets = _asset_server(bridge.files, cfg) if cfg.assets_port else None
    bus.ready()
    log.info(
        "Foxglove: open ws://%s:%d (Open connection > Foxglove WebSocket); URDF %s",
        "localhost" if cfg.host in ("127.0.0.1", "0.0.0.0") else cfg.host,
        bridge.port,
        http_url("localhost", assets.port, cfg.robot) if assets else "through the WebSocket only",
    )
    try:
        bridge.forward(stop)
    finally:
        bridge.close()
        if assets is not None:
            assets.stop()
        log.info("foxglove bridge: %s", bridge.summary())


def lower_priority(niceness: int) -> None:
    """Add ``niceness`` to every thread of this process (Linux keeps one per thread, and the
    bus's threads exist already); threads started later inherit it from their starter. The
    bridge is a viewer, never part of the control loop: when the 2 cores are contended, the
    loop's processes run first."""
    if niceness <= 0:
        return
    tasks = Path("/proc/self/task")
    if not tasks.is_dir():  # not Linux: a process-wide niceness
        os.nice(niceness)
        return
    for task in tasks.iterdir():
        tid = int(task.name)
        try:
            os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + niceness))
        except ProcessLookupError:  # the thread ended meanwhile
            continue
    log.info("bridge threads niced by %d (a viewer yields to the control loop)", niceness)


def _asset_server(files: PackageFiles, cfg: FoxgloveConfig) -> AssetServer:
    try:
        return AssetServer(files, cfg.host, cfg.assets_port).start()
    except OSError as exc:
        log.warning(
            "cannot serve assets on %s:%d (%s); using a free port, which the shipped layout's URDF URL does not name",
            cfg.host,
            cfg.assets_port,
            exc,
        )
        return AssetServer(files, cfg.host, 0).start()


def assets_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="surrogate foxglove assets", description="serve the iCub URDF and meshes")
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=FoxgloveConfig().assets_port)
    parser.add_argument("--robot", default=FoxgloveConfig().robot)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    server = AssetServer(PackageFiles(args.robot), args.host, args.port).start()
    log.info("serving %s until Ctrl-C", http_url("localhost", server.port, args.robot))
    stop = threading.Event()
    install_stop_signals(stop)
    stop.wait()
    server.stop()
    return 0


def layout_main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="surrogate foxglove layout", description="write the Foxglove layout")
    parser.add_argument("--out", type=Path, default=LAYOUT_PATH, help=f"where to write it ({LAYOUT_PATH})")
    parser.add_argument("--namespace", default="surrogate", help="key prefix of the topics it shows")
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(layout_json(args.namespace))
    print(f"wrote {args.out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["layout"]:
        return layout_main(argv[1:])
    if argv[:1] == ["assets"]:
        return assets_main(argv[1:])
    return service_main(SERVICE, FoxgloveConfig, run, argv, description=__doc__, role="evaluator")


if __name__ == "__main__":
    sys.exit(main())
