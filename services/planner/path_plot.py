"""Fig. 5 of seed 001: the robot's base path in the map frame, with the comfort circle Γ, the
target and the desired pose M* (matplotlib, written to a PNG; imported only by reports)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from services.planner.geometry import Pose2D


def plot_base_path(
    path: Sequence[Pose2D] | np.ndarray,
    m_star: Pose2D,
    out_png: Path,
    comfort_centre: tuple[float, float] | None = None,
    comfort_radius_m: float | None = None,
    target: Pose2D | None = None,
    title: str = "Base path (CoM) to M*, outside Γ",
    arrow_every_m: float = 0.3,
) -> Path:
    """Draw ``path`` (poses, or an array (n, 2) or (n, 3) of x, y [m] and heading [rad]) with M*,
    Γ (centre, radius R [m]) and the ``target``; headings as arrows about every ``arrow_every_m``."""
    xyt = _as_array(path)
    if len(xyt) == 0:
        raise ValueError("the base path is empty")
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(xyt[:, 0], xyt[:, 1], color="tab:blue", lw=1.5, label="robot CoM path")
    ax.plot(*xyt[0, :2], "o", color="tab:blue", label="start")
    if xyt.shape[1] == 3:
        travelled = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xyt[:, :2], axis=0).T))])
        marks = np.searchsorted(travelled, np.arange(0.0, travelled[-1] + 1e-9, arrow_every_m))
        for i in np.unique(np.append(marks, len(xyt) - 1)):
            x, y, t = xyt[min(i, len(xyt) - 1)]
            ax.arrow(x, y, 0.08 * math.cos(t), 0.08 * math.sin(t), head_width=0.03, color="tab:blue", lw=0.8)
    if comfort_centre is not None and comfort_radius_m is not None:
        circle = plt.Circle(
            comfort_centre,
            comfort_radius_m,
            fill=False,
            ls="--",
            color="tab:red",
            label=f"Γ (R = {comfort_radius_m:.2f} m)",
        )
        ax.add_patch(circle)
    if target is not None:
        ax.plot(target.x, target.y, "s", color="black", label="target")
        ax.arrow(
            target.x,
            target.y,
            0.12 * math.cos(target.theta),
            0.12 * math.sin(target.theta),
            head_width=0.03,
            color="black",
        )
    ax.plot(m_star.x, m_star.y, "*", ms=14, color="tab:green", label="M*")
    ax.arrow(
        m_star.x,
        m_star.y,
        0.12 * math.cos(m_star.theta),
        0.12 * math.sin(m_star.theta),
        head_width=0.03,
        color="tab:green",
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("map x [m]")
    ax.set_ylabel("map y [m]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out_png, dpi=100)
    plt.close(fig)
    return out_png


def _as_array(path: Sequence[Pose2D] | np.ndarray) -> np.ndarray:
    if isinstance(path, np.ndarray):
        a = np.asarray(path, float)
        if a.ndim != 2 or a.shape[1] not in (2, 3):
            raise ValueError(f"path array must have shape (n, 2) or (n, 3) [m, m, rad], got {a.shape}")
        return a
    return np.array([[p.x, p.y, p.theta] for p in path], float).reshape(-1, 3)
