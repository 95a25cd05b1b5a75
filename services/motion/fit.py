"""``python -m services.motion.fit``: generate (or read) demonstrations, fit the human motion model,
write the model file, the demonstrations as MCAP and Figs. 2-3 like PNGs.

Example (what ``docs/motion.md`` reports)::

    python -m services.motion.fit --trials 20 --seed 0 --out out/motion
    python -m services.motion.fit --demonstrations out/motion/demonstrations.mcap --out out/refit

Writes ``OUT/human_motion.npz`` (:mod:`services.motion.model_file`), ``OUT/demonstrations.mcap``
(:mod:`services.motion.demonstrations.mcap_store`; open it in Foxglove), ``OUT/fig2_head_torso.png``
and ``OUT/fig3_wrist.png``, and prints a summary.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from services.motion.demonstrations.generator import generate_demonstrations
from services.motion.demonstrations.mcap_store import read_demonstrations, write_demonstrations
from services.motion.figures import plot_head_torso, plot_wrist
from services.motion.human_model import HumanMotionModel
from services.motion.model_file import save_model


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=20, help="generated trials per action (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="generator seed (default 0)")
    parser.add_argument("--demonstrations", type=Path, help="read demonstrations from this MCAP instead of generating")
    parser.add_argument("--components", type=int, default=4, help="Gaussians per coordinate (default 4, the paper's)")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--no-figures", action="store_true")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.demonstrations is not None:
        demos = read_demonstrations(args.demonstrations)
        print(f"read {len(demos)} demonstrations from {args.demonstrations}")
    else:
        demos = generate_demonstrations(args.trials, args.seed)
        path = write_demonstrations(args.out / "demonstrations.mcap", demos)
        print(f"generated {len(demos)} demonstrations (seed {args.seed}) -> {path}")
    start = time.perf_counter()
    model = HumanMotionModel(n_components=args.components).fit(demos)
    print(f"fitted {len(model.actions_)} actions in {time.perf_counter() - start:.1f} s")
    for key, action in model.actions_.items():
        print(f"  {key:13s} {model.n_demonstrations_[key]:3d} demonstrations, {action.duration_s:.2f} s")
    print(f"model -> {save_model(args.out / 'human_motion.npz', model)}")
    if not args.no_figures:
        print(
            f"figures -> {plot_head_torso(model, demos, args.out / 'fig2_head_torso.png')}, "
            f"{plot_wrist(model, demos, args.out / 'fig3_wrist.png')}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
