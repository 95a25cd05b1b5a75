"""Figure of the marker evaluation: error against distance, with and without depth fusion."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from services.vision.marker_evaluation import MarkerEvaluation


def plot_marker_errors(evaluation: MarkerEvaluation, path: Path, title: str = "") -> Path:
    """Write a PNG of position [mm] and angle [deg] error against camera-marker distance [m] to
    ``path``: one point per view, depth-fused and plain IPPE, the 5 mm / 1° targets dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    distance = np.array([v.distance_m for v in evaluation.views])
    fig, (ax_mm, ax_deg) = plt.subplots(1, 2, figsize=(10, 3.8))
    for attr, label, colour in (("fused", "IPPE + depth plane", "tab:blue"), ("pnp", "IPPE only", "tab:orange")):
        mm = np.array([getattr(v, f"{attr}_mm") for v in evaluation.views])
        deg = np.array([getattr(v, f"{attr}_deg") for v in evaluation.views])
        ax_mm.scatter(distance, mm, s=9, alpha=0.6, label=label, color=colour)
        ax_deg.scatter(distance, deg, s=9, alpha=0.6, label=label, color=colour)
    for ax, target, unit in ((ax_mm, 5.0, "position error [mm]"), (ax_deg, 1.0, "angle error [deg]")):
        ax.axhline(target, color="k", linestyle="--", linewidth=1, label=f"target {target:g}")
        ax.set_yscale("log")
        ax.set_xlabel("camera-marker distance [m]")
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3, which="both")
    ax_mm.legend(loc="lower right", fontsize=8)
    fig.suptitle(title or f"HMD marker, {len(evaluation.views)} seeded views, camera noise on")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
