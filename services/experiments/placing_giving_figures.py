"""Figures of the placing-giving experiment, like seed 000's Figs. 4-6: for each action, the human
model against the human-like controller against the baseline, from the recorded joint states:
torso and head yaw, pitch, roll [deg] and the wrist in normalised coordinates over time."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from services.motion.actions import ALL_ACTIONS
from services.motion.human_model import HumanMotionModel
from services.motion.workspace_map import WorkspaceMap

STYLE_LINES = {"human_like": ("tab:blue", "human-like"), "minimum_jerk": ("tab:red", "baseline")}


def _plot_part(scores: dict[tuple[str, str], dict[str, Any]], part: str, path: Path, title: str) -> Path:
    keys = [a.key for a in ALL_ACTIONS if any(k == a.key for k, _ in scores)]
    fig, axes = plt.subplots(len(keys), 3, figsize=(12, 2.2 * len(keys) + 0.8), sharex=True, squeeze=False)
    for row, key in enumerate(keys):
        human_drawn = False
        for style, (colour, label) in STYLE_LINES.items():
            s = scores.get((key, style))
            if s is None:
                continue
            series = s["_series"]
            t = np.arange(len(series["robot_ypr"][part])) / 200.0
            for col in range(3):
                ax = axes[row][col]
                if not human_drawn:
                    ax.plot(t, np.degrees(series["human_ypr"][part][:, col]), "k--", lw=1.2, label="human model")
                ax.plot(t, np.degrees(series["robot_ypr"][part][:, col]), color=colour, lw=1.0, label=label)
            human_drawn = True
        axes[row][0].set_ylabel(f"{key}\n[deg]")
    for col, name in enumerate(("yaw", "pitch", "roll")):
        axes[0][col].set_title(name)
        axes[-1][col].set_xlabel("time from onset [s]")
    axes[0][-1].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _plot_wrist(scores: dict[tuple[str, str], dict[str, Any]], path: Path) -> Path:
    ws = WorkspaceMap()
    keys = [a.key for a in ALL_ACTIONS if any(k == a.key for k, _ in scores)]
    fig, axes = plt.subplots(len(keys), 3, figsize=(12, 2.2 * len(keys) + 0.8), sharex=True, squeeze=False)
    for row, key in enumerate(keys):
        human_drawn = False
        for style, (colour, label) in STYLE_LINES.items():
            s = scores.get((key, style))
            if s is None:
                continue
            robot = ws.robot_to_normalised(s["_series"]["wrist"])
            human = ws.human_to_normalised(s["_series"]["human_wrist"])
            t = np.arange(len(robot)) / 200.0
            for col in range(3):
                if not human_drawn:
                    axes[row][col].plot(t, human[:, col], "k--", lw=1.2, label="human model")
                axes[row][col].plot(t, robot[:, col], color=colour, lw=1.0, label=label)
            human_drawn = True
        axes[row][0].set_ylabel(f"{key}\n[arm lengths]")
    for col, name in enumerate(("x (forward)", "y (left)", "z (up)")):
        axes[0][col].set_title(f"wrist {name}")
        axes[-1][col].set_xlabel("time from onset [s]")
    axes[0][-1].legend(fontsize=7)
    fig.suptitle("Wrist in normalised coordinates (offset from the shoulder / arm length), from the recorded joints")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_all(model: HumanMotionModel, scores: dict[tuple[str, str], dict[str, Any]], out_dir: Path) -> list[Path]:
    """Fig. 4-like (torso), Fig. 5-like (head), Fig. 6-like (wrist) PNGs in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return [
        _plot_part(scores, "torso", out_dir / "fig4_torso.png", "Torso: human model, human-like controller, baseline (recorded)"),
        _plot_part(scores, "head", out_dir / "fig5_head.png", "Head (in the torso): human model, human-like controller, baseline (recorded)"),
        _plot_wrist(scores, out_dir / "fig6_wrist.png"),
    ]  # fmt: skip
