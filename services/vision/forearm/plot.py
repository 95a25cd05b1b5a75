"""Figures of the forearm evaluation: error against distance, and tracking error against lift."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from services.vision.forearm.evaluation import ForearmEvaluation


def plot_forearm_errors(evaluation: ForearmEvaluation, path: Path, target_mm: float = 20.0) -> Path:
    """Two panels (PNG at ``path``): registration error [mm] against the camera-forearm distance
    [m]; tracking error [mm] against how far the raised forearm has moved [m]."""
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    distance = np.array([e.distance_m for e in evaluation.views])
    error = np.array([e.error_mm for e in evaluation.views])
    found = np.isfinite(error)
    left.scatter(distance[found], error[found], s=12, label="registered (FPFH + RANSAC + ICP)")
    if (~found).any():
        left.scatter(
            distance[~found], np.full((~found).sum(), 0.3), marker="x", color="red", label="not found (at 0.3)"
        )
    left.axhline(target_mm, color="grey", linestyle="--", label=f"target {target_mm:.0f} mm")
    left.set(xlabel="camera - forearm distance [m]", ylabel="position error [mm]", yscale="log")
    left.set_title("single views of the resting arm, noise on")
    left.legend(fontsize=8)
    lift = np.array([e.lift_m for e in evaluation.tracking])
    tracked = np.array([e.error_mm for e in evaluation.tracking])
    ok = np.isfinite(tracked)
    right.scatter(lift[ok] * 100, tracked[ok], s=12, color="tab:green", label="tracked (ICP from the last pose)")
    if (~ok).any():
        right.scatter(lift[~ok] * 100, np.full((~ok).sum(), 0.3), marker="x", color="red", label="lost (at 0.3)")
    right.axhline(target_mm, color="grey", linestyle="--")
    right.set(xlabel="forearm raised by [cm]", ylabel="position error [mm]", yscale="log")
    right.set_title("arm raised at the shoulder, 15 Hz")
    right.legend(fontsize=8)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
