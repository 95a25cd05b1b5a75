"""The navigation laws on an exactly integrated unicycle, from many seeded starts: what the
planner's unit tests assert, as a distribution (docs/planner.md). Sim time only, no wall clock.

For each start (outside Γ, random heading, random user heading) targeted navigation runs to M* for
the head (Γ round the head) and for the forearm (Γ round the user's head) with the iCub's
parameters, at a control period of ``--dt`` [s] (0.7: once per walking step). Reports the closest
approach to Γ's centre less R, the final position and heading errors at M*, the sim time taken and
the command bounds; writes a Fig. 5-like PNG of the first head run. Run::

    python benchmarks/planner_laws.py [--runs 200] [--dt 0.05] [--json PATH] [--png PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from planner_unicycle import simulate

from services.planner.geometry import Pose2D, wrap_angle
from services.planner.path_plot import plot_base_path
from services.planner.targeted import TargetedNavigator, desired_pose, params_for


def _one(start: Pose2D, user: Pose2D, target_name: str, dt_s: float) -> dict[str, float | bool]:
    params = params_for(target_name)
    target = user if target_name == "user_head" else user.compose(Pose2D(0.15, -0.26, 0.0))
    nav = TargetedNavigator(params, body_part=True)

    def control(pose: Pose2D):
        step = nav.step(pose, target, comfort_centre=user)
        return step.command, step, step.done

    run = simulate(start, control, dt_s, 600.0)
    goal, end = desired_pose(target, params), run.poses[-1]
    v = [c.v_mps for c in run.commands] or [0.0]
    w = [abs(c.w_rps) for c in run.commands] or [0.0]
    return {
        "arrived": bool(run.records[-1].done),
        "min_distance_minus_R_m": min(p.distance_to(user) for p in run.poses) - params.comfort_radius_m,
        "final_position_error_m": end.distance_to(goal),
        "final_heading_error_deg": abs(math.degrees(wrap_angle(end.theta - goal.theta))),
        "sim_time_s": len(run.commands) * dt_s,
        "max_v_mps": max(v),
        "min_v_mps": min(v),
        "max_abs_w_rps": max(w),
        "_poses": run.poses,  # type: ignore[dict-item]
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--dt", type=float, default=0.05)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=Path("benchmarks/results/planner_laws.json"))
    parser.add_argument("--png", type=Path, default=Path("benchmarks/results/planner_fig5_head.png"))
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    out: dict[str, object] = {"runs": args.runs, "dt_s": args.dt, "seed": args.seed}
    for target_name in ("user_head", "user_forearm"):
        rows = []
        for i in range(args.runs):
            user = Pose2D(0.0, 0.0, float(rng.uniform(-math.pi, math.pi)))
            r, bearing = (
                rng.uniform(params_for(target_name).comfort_radius_m + 0.02, 3.5),
                rng.uniform(-math.pi, math.pi),
            )
            start = Pose2D(r * math.cos(bearing), r * math.sin(bearing), float(rng.uniform(-math.pi, math.pi)))
            row = _one(start, user, target_name, args.dt)
            poses = row.pop("_poses")
            if i == 0 and target_name == "user_head":
                params = params_for(target_name)
                plot_base_path(poses, desired_pose(user, params), args.png, (0.0, 0.0), params.comfort_radius_m, user)  # type: ignore[arg-type]
            rows.append(row)
        figures = {
            "arrived": sum(bool(r["arrived"]) for r in rows),
            "min_distance_minus_R_m": min(float(r["min_distance_minus_R_m"]) for r in rows),
            "final_position_error_m": max(float(r["final_position_error_m"]) for r in rows),
            "final_heading_error_deg": max(float(r["final_heading_error_deg"]) for r in rows),
            "sim_time_s_median": float(np.median([r["sim_time_s"] for r in rows])),
            "sim_time_s_max": max(float(r["sim_time_s"]) for r in rows),
            "v_range_mps": [min(float(r["min_v_mps"]) for r in rows), max(float(r["max_v_mps"]) for r in rows)],
            "max_abs_w_rps": max(float(r["max_abs_w_rps"]) for r in rows),
            "min_distance_minus_R_m_percentiles": np.percentile([r["min_distance_minus_R_m"] for r in rows], [0, 5, 50]).tolist(),
            "final_position_error_m_percentiles": np.percentile([r["final_position_error_m"] for r in rows], [50, 95, 100]).tolist(),
        }  # fmt: skip
        out[target_name] = figures
        print(f"{target_name}: {figures['arrived']}/{args.runs} arrived (dt {args.dt} s)")
        for key, value in figures.items():
            if key != "arrived":
                print(f"  {key:38s} {value}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=2))
    print(f"wrote {args.json} and {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
