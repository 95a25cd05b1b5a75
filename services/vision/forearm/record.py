"""Record the forearm template from the simulator and save it (``.npz``, versioned).

MUJOCO_GL=egl python -m services.vision.forearm.record --out out/forearm_template.npz
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("out/forearm_template.npz"), help="where to write it")
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    from services.vision.forearm.template_recording import record_template
    from services.vision.forearm.views import ForearmScene

    scene = ForearmScene()
    try:
        template = record_template(scene)
    finally:
        scene.close()
    path = template.save(args.out)
    print(f"forearm template: {len(template.points_m)} points, {template.metadata['viewpoints']} -> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
