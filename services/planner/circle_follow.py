"""Following the comfort circle Γ: the nonholonomic circle-following law of seed 001, eq. (7),
after Canudas de Wit et al. (its ref. [20]).

Errors relative to a circle of centre ``c`` and radius R travelled counter-clockwise (κ = +1/R) or
clockwise (κ = −1/R): ``e_n``, the signed normal error, positive on the right of the direction of
travel (outside Γ for κ > 0, inside for κ < 0), so ``1 + κ e_n = r / R`` with ``r`` the distance to
the centre; ``e_θ``, the heading minus the circle's tangent direction [rad]. In these errors
``ė_n = −v sin e_θ`` and ``ė_θ = ω − v κ cos e_θ / (1 + κ e_n)``, and eq. (7)

    ω = (κ cos e_θ / (1 + κ e_n) − λ2 e_θ + λ1 e_n sin e_θ / e_θ) · v

makes ``V = λ1 e_n² / 2 + e_θ² / 2`` decrease as ``V̇ = −λ2 v e_θ²`` (local stability to Γ, with
the paper's λ1 = 10, λ2 = 5: along the arc, ``e_n'' + λ2 e_n' + λ1 e_n = 0``, damping ratio 0.79).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from services.planner.geometry import Pose2D, wrap_angle


@dataclass(frozen=True)
class CircleErrors:
    """``normal_m`` e_n [m], ``heading_rad`` e_θ [rad], ``curvature_per_m`` κ [1/m], ``radius_to_centre_m`` r [m]."""

    normal_m: float
    heading_rad: float
    curvature_per_m: float
    radius_to_centre_m: float


def circle_errors(robot: Pose2D, centre_x: float, centre_y: float, radius_m: float, direction: int) -> CircleErrors:
    """e_n and e_θ of ``robot`` (map frame) for the circle travelled counter-clockwise
    (``direction`` = +1) or clockwise (−1)."""
    if direction not in (1, -1):
        raise ValueError(f"circle direction must be +1 (counter-clockwise) or -1 (clockwise), got {direction}")
    if not radius_m > 0:
        raise ValueError(f"circle radius must be > 0 [m], got {radius_m}")
    dx, dy = robot.x - centre_x, robot.y - centre_y
    r = math.hypot(dx, dy)
    radial = math.atan2(dy, dx) if r > 0 else robot.theta - direction * math.pi / 2
    tangent = radial + direction * math.pi / 2
    return CircleErrors(
        normal_m=direction * (r - radius_m),
        heading_rad=wrap_angle(robot.theta - tangent),
        curvature_per_m=direction / radius_m,
        radius_to_centre_m=r,
    )


def circle_following_rate(
    errors: CircleErrors, v_mps: float, lambda1: float, lambda2: float, feedforward_v_mps: float | None = None
) -> float:
    """ω [rad/s] of eq. (7) at forward speed ``v_mps`` (unbounded: the caller clamps it).

    ``feedforward_v_mps``: the speed actually commanded, if lower than ``v_mps`` (a speed cap): the
    curvature term ``κ cos e_θ / (1 + κ e_n)`` then uses it, so that a slowed robot turns only as
    much as the circle needs at its speed, while the error terms keep their gain at ``v_mps``. With
    ``None`` (or equal speeds) this is eq. (7) exactly.
    """
    e_n, e_t, kappa = errors.normal_m, errors.heading_rad, errors.curvature_per_m
    sinc = math.sin(e_t) / e_t if abs(e_t) > 1e-9 else 1.0
    denominator = 1.0 + kappa * e_n
    if denominator <= 1e-6:
        raise ValueError(f"eq. (7) is singular at the circle's centre (1 + κ e_n = {denominator:.3g})")
    v_ff = v_mps if feedforward_v_mps is None else feedforward_v_mps
    return kappa * math.cos(e_t) / denominator * v_ff + (-lambda2 * e_t + lambda1 * e_n * sinc) * v_mps


def segment_cuts_disc(ax: float, ay: float, bx: float, by: float, cx: float, cy: float, radius_m: float) -> bool:
    """Whether the segment from (ax, ay) to (bx, by) passes strictly inside the disc of centre
    (cx, cy) and radius ``radius_m`` [m]."""
    sx, sy = bx - ax, by - ay
    length2 = sx * sx + sy * sy
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((cx - ax) * sx + (cy - ay) * sy) / length2))
    return math.hypot(ax + t * sx - cx, ay + t * sy - cy) < radius_m
