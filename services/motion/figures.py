"""Figures like seed 000's Figs. 2-3: GMR of head and torso (yaw, pitch, roll) and of the wrist
(x, y, z) over time, per action, over the demonstrations they were fitted on. Euler angles are
for figures only (z-y'-x'', :mod:`services.motion.quaternions`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from services.motion import quaternions as Q
from services.motion.actions import ALL_ACTIONS
from services.motion.demonstrations.demonstration import Demonstration
from services.motion.human_model import HumanMotionModel

COLOURS = {"left": "tab:blue", "centre": "tab:green", "right": "tab:red"}


def plot_head_torso(model: HumanMotionModel, demos: Sequence[Demonstration], path: Path) -> Path:
    """Fig. 2: head (in the torso) and torso (in the actor frame) yaw, pitch, roll [deg] against time."""
    fig, axes = plt.subplots(4, 3, figsize=(12, 11), sharex=True)
    for row, (kind, part) in enumerate((("place", "head"), ("place", "torso"), ("give", "head"), ("give", "torso"))):
        for action in (a for a in ALL_ACTIONS if a.kind == kind):
            trajectory = model.trajectory(action)
            mean = np.rad2deg(Q.to_euler_ypr(trajectory.head_xyzw if part == "head" else trajectory.torso_xyzw))
            for d in (d for d in demos if d.action == action):
                ypr = np.rad2deg(Q.to_euler_ypr(d.head_xyzw if part == "head" else d.torso_xyzw))
                for j in range(3):
                    axes[row, j].plot(d.time_s, ypr[:, j], color=COLOURS[action.side], alpha=0.15, lw=0.7)
            for j in range(3):
                axes[row, j].plot(trajectory.time_s, mean[:, j], color=COLOURS[action.side], lw=2, label=action.side)
        for j, name in enumerate(("yaw", "pitch", "roll")):
            axes[row, j].set_title(f"{kind} · {part} {name}", fontsize=9)
            axes[row, j].set_ylabel("deg")
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time from onset [s]")
    fig.suptitle("GMR of head and torso (thick) over the demonstrations (thin)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def plot_wrist(model: HumanMotionModel, demos: Sequence[Demonstration], path: Path) -> Path:
    """Fig. 3: wrist x, y, z [m] (actor frame, human scale) against time, mean ± 2σ."""
    fig, axes = plt.subplots(2, 3, figsize=(12, 6), sharex=True)
    for row, kind in enumerate(("place", "give")):
        for action in (a for a in ALL_ACTIONS if a.kind == kind):
            trajectory = model.trajectory(action)
            sd = np.sqrt(np.diagonal(trajectory.wrist_covariance_m2, axis1=1, axis2=2))
            for d in (d for d in demos if d.action == action):
                for j in range(3):
                    axes[row, j].plot(d.time_s, d.wrist_m[:, j], color=COLOURS[action.side], alpha=0.15, lw=0.7)
            for j in range(3):
                ax = axes[row, j]
                ax.plot(
                    trajectory.time_s, trajectory.wrist_m[:, j], color=COLOURS[action.side], lw=2, label=action.side
                )
                ax.fill_between(
                    trajectory.time_s,
                    trajectory.wrist_m[:, j] - 2 * sd[:, j],
                    trajectory.wrist_m[:, j] + 2 * sd[:, j],
                    color=COLOURS[action.side],
                    alpha=0.15,
                )
        for j, name in enumerate("xyz"):
            axes[row, j].set_title(f"{kind} · wrist {name}", fontsize=9)
            axes[row, j].set_ylabel("m")
    axes[0, 0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time from onset [s]")
    fig.suptitle("GMR of the wrist (mean ± 2σ) over the demonstrations (thin)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
