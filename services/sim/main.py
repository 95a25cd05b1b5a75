"""``surrogate sim``: the MuJoCo simulator service.

Steps the iCub in its room on sim time (implicit integrator, 2.5 ms step) paced at ``--rtf``, and
publishes joint states, wrist wrenches and the clock (200 Hz, one tick every 5 ms), the full state
for renderers (``sim/state``, 15 Hz: ``surrogate camera`` turns it into the RGB-D head camera),
frame transforms, odometry, grasp states and ground truth (``truth/*``, evaluation only). Accepts
``cmd/joints/{group}``, ``cmd/base_velocity`` and ``cmd/grasp``.

    surrogate sim [--rtf 1.0] [--base-mode free|planar] [--no-camera] ...
    surrogate sim --lockstep --lockstep-wait-for camera,head   # deterministic: waits for answers
    surrogate sim snapshot --out DIR [--base-mode free|planar]   # DIR/head_camera.png, DIR/overview.png
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import threading
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede importing mujoco

from services.bus_api import Bus
from services.runtime import service_main
from services.sim.config import SimConfig


def run(bus: Bus, cfg: SimConfig, stop: threading.Event) -> None:
    from services.cpu_priority import request_short_slice
    from services.sim.node import LockstepStartError, SimNode

    if cfg.cpu_slice_ms:
        request_short_slice(cfg.cpu_slice_ms * 1e-3)
    node = SimNode(bus, cfg)
    try:
        node.run(stop)
    except LockstepStartError as exc:
        logging.getLogger("surrogate.sim").error("%s", exc)
        raise SystemExit(3) from None
    finally:
        node.close()


def snapshot_main(argv: list[str]) -> int:
    from services.sim.snapshot import write_snapshots
    from sim.scene import SceneConfig

    parser = argparse.ArgumentParser(prog="surrogate sim snapshot", description="write PNGs of the scene")
    parser.add_argument("--out", type=Path, required=True, help="directory for head_camera.png and overview.png")
    parser.add_argument("--base-mode", default="free", choices=["free", "planar"])
    args = parser.parse_args(argv)
    paths = write_snapshots(args.out, SceneConfig(base_mode=args.base_mode))
    for path in paths.values():
        print(path)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args and args[0] == "snapshot":
        return snapshot_main(args[1:])
    return service_main("sim", SimConfig, run, args, description=__doc__)


if __name__ == "__main__":
    sys.exit(main())
