"""The report of a drink or raise-arm experiment: one PNG with the base paths round Γ and M* (seed
001, Fig. 5), the distance to the body part over time, the BCI selections with their latency, each
phase's duration, and the summary in the title."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def plot_report(report: dict[str, Any], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    runs = report["per_run"]
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    paths, dist, sel, phases = axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1]
    for run in runs:
        label = f"seed {run['seed']}: {run['outcome']}"
        if "path" in run:
            xy = list(zip(*run["path"], strict=True))
            (line,) = paths.plot(xy[0], xy[1], lw=1.2, label=label)
            cx, cy = run["target_xy"]
            paths.add_patch(Circle((cx, cy), run["comfort_radius_m"], fill=False, ls="--", color=line.get_color()))
            mx, my, mt = run["m_star"]
            paths.annotate("", (mx + 0.15 * _cos(mt), my + 0.15 * _sin(mt)), (mx, my),
                           arrowprops={"arrowstyle": "->", "color": line.get_color()})  # fmt: skip
            paths.plot([mx], [my], marker="*", ms=12, color=line.get_color())
        if "distance_series" in run:
            t, d = zip(*run["distance_series"], strict=True)
            dist.plot(t, d, lw=1.0, label=label)
        lat = [(s["gaze_s"], s["latency_s"]) for s in run["selections"] if s["latency_s"] is not None]
        missed = [s["gaze_s"] for s in run["selections"] if s["latency_s"] is None]
        if lat:
            sel.scatter(*zip(*lat, strict=True), s=18, label=label)
        if missed:
            sel.scatter(missed, [0.0] * len(missed), marker="x", color="k")
    r = report.get("comfort_radius_m")
    if r:
        dist.axhline(r, color="tab:red", ls="--", label="R")
        dist.axhline(r - 0.02, color="tab:red", ls=":", label="R - 2 cm")
    paths.set(aspect="equal", xlabel="x [m] (world)", ylabel="y [m]", title="base path, Γ (dashed) and M* (star)")
    dist.set(xlabel="sim time [s]", ylabel="base to the body part [m]", title="distance to the user")
    sel.set(
        xlabel="gaze arrival [s of sim time]", ylabel="latency to intent [s]", title="BCI selections (x: no intent)"
    )
    names: list[str] = []
    for run in runs:
        for p in run["phases"]:
            if p["state"] not in names:
                names.append(p["state"])
    bottom = [0.0] * len(runs)
    for name in names:
        heights = [sum(p["duration_s"] for p in run["phases"] if p["state"] == name) for run in runs]
        phases.bar([str(run["seed"]) for run in runs], heights, bottom=bottom, label=name)
        bottom = [b + h for b, h in zip(bottom, heights, strict=True)]
    phases.set(xlabel="seed", ylabel="sim time [s]", title="phase durations")
    phases.legend(fontsize=7)
    for ax in (paths, dist, sel):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.suptitle(summary_line(report))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def summary_line(report: dict[str, Any]) -> str:
    def fmt(key: str, scale: float = 1.0, unit: str = "") -> str:
        value = report.get(key)
        return "-" if value is None else f"{value * scale:.3g}{unit}"

    line = (f"{report['experiment']}: {report['successes']}/{report['runs']} succeeded; min distance "
            f"{fmt('min_distance_m', 100, ' cm')} (R {fmt('comfort_radius_m', 100, ' cm')}); final error "
            f"{fmt('final_position_error_m', 100, ' cm')}, {fmt('final_heading_error_deg', 1, ' deg')}")  # fmt: skip
    if report["experiment"] == "drink":
        line += f"; mouth {fmt('mouth_error_m', 100, ' cm')}"
    else:
        line += f"; lift {fmt('lift_m', 100, ' cm')}"
    return line


def _cos(a: float) -> float:
    import math

    return math.cos(a)


def _sin(a: float) -> float:
    import math

    return math.sin(a)
