"""The Fig. 5-like plot of a base path with Γ and M* is written as a PNG."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from services.planner.geometry import Pose2D
from services.planner.path_plot import plot_base_path
from services.planner.targeted import TargetedNavigator, desired_pose, params_for
from tests.planner_unicycle import simulate


def test_a_navigated_path_is_drawn_with_gamma_and_m_star(tmp_path: Path) -> None:
    user, params = Pose2D(0.0, 0.0, 0.0), params_for("user_head")
    nav = TargetedNavigator(params)

    def control(pose: Pose2D):
        step = nav.step(pose, user)
        return step.command, step, step.done

    run = simulate(Pose2D(-1.5, -1.0, 0.0), control, 0.1, 300.0)
    png = plot_base_path(
        run.poses, desired_pose(user, params), tmp_path / "fig5.png", (user.x, user.y), params.comfort_radius_m, user
    )
    image = mpimg.imread(png)
    assert image.shape[0] > 100 and image.shape[1] > 100
    assert np.std(image[..., :3]) > 0.01  # something was drawn


def test_a_bad_path_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="shape"):
        plot_base_path(np.zeros((4, 5)), Pose2D(0, 0, 0), tmp_path / "x.png")
    with pytest.raises(ValueError, match="empty"):
        plot_base_path([], Pose2D(0, 0, 0), tmp_path / "x.png")
