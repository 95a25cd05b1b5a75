"""A seeded generator of human demonstrations of the six actions (human scale, actor frame).

Each property is a published regularity of human motor control (sources in ``docs/motion.md``):

- the wrist follows a **curved path** (outward bow in the horizontal plane, an early lift over
  the table) with an **asymmetric speed profile** peaking before mid-movement
  (:func:`~services.motion.demonstrations.profiles.beta_progress`), not minimum jerk's straight line
  and symmetric bell;
- **placing approaches slower**: longer movement and a longer deceleration (the peak earlier);
- for a handover the **hand is held out** towards the partner (80 % of the arm's reach) and held
  still there while the partner takes the object;
- **gaze** follows the fixation chain of seed 000 (giving: Object, then Face and Hand; placing:
  Object, then Final), sampled from a generating :class:`~services.motion.gaze_chain.GazeChain`;
  the **head turns towards each fixation**, taking a share that grows with the gaze shift's
  amplitude, starting just after the eyes and reaching the goal before the hand does;
- the **torso turns with the target's eccentricity** (yaw growing faster than linearly with the
  bearing), leans forward and rolls a little, starting with the hand and ending after it;
- **trial-to-trial variability** in duration, endpoint, speed-peak timing, path curvature, head
  share and torso gain, and in the fixation sequence.

All numbers are in :class:`GeneratorSettings`; the same seed gives the same demonstrations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.motion import quaternions as Q
from services.motion.actions import ALL_ACTIONS, Action
from services.motion.demonstrations.demonstration import Demonstration
from services.motion.demonstrations.profiles import beta_progress, bump, early_bump, head_share_rad
from services.motion.gaze_chain import STATES_OF_ACTION, Fixation, GazeChain
from services.motion.scene_geometry import human_targets, seat_bearing_of_side
from services.motion.workspace_map import HUMAN_ARM_LENGTH_M, ICUB_ARM_LENGTH_M

EYES_ABOVE_SHOULDERS_M = 0.17 * HUMAN_ARM_LENGTH_M / ICUB_ARM_LENGTH_M
"""Eye height above the actor frame's origin [m] (the iCub's 0.17 m, scaled)."""


@dataclass(frozen=True)
class GeneratorSettings:
    """Every number the generator uses. Durations [s], angles [rad], lengths [m] (human scale)."""

    sample_rate_hz: float = 120.0
    move_duration_s: tuple[float, float] = (1.35, 1.15)
    """Movement time (onset to arrival) for (place, give)."""
    hold_s: tuple[float, float] = (0.25, 0.40)
    """Still time after arrival: the can set down (place), the hand held out (give)."""
    duration_cv: float = 0.08
    speed_peak_fraction: tuple[float, float] = (0.30, 0.44)
    """Where the wrist's speed peaks, as a fraction of the movement (place, give)."""
    speed_peak_sd: float = 0.02
    lateral_bow: float = 0.08
    """Outward bow of the wrist path at its middle, as a fraction of the path length."""
    lift_m: tuple[float, float] = (0.04, 0.0)
    """Extra lift of the wrist over the table, early in the path (place, give)."""
    curvature_cv: float = 0.2
    endpoint_sd_m: float = 0.012
    amplitude_cv: float = 0.03
    head_threshold_rad: float = np.deg2rad(8.0)
    head_gain: tuple[float, float] = (0.75, 0.5)
    """Head share of gaze shifts past the threshold, (azimuth, elevation)."""
    head_gain_sd: float = 0.05
    head_delay_s: float = 0.03
    """The head starts this long after the eyes."""
    head_duration_s: tuple[float, float] = (0.25, 0.004)
    """Head movement time: intercept [s] + slope [s/deg] of the head's amplitude."""
    head_roll_per_yaw: float = 0.1
    torso_yaw_gain: float = 0.25
    torso_yaw_eccentricity_rad: float = np.deg2rad(60.0)
    """Torso yaw = gain · bearing · (1 + |bearing| / this): it grows faster than the bearing."""
    torso_pitch_rad: tuple[float, float] = (np.deg2rad(10.0), np.deg2rad(6.0))
    torso_roll_per_yaw: float = -0.15
    torso_gain_cv: float = 0.1
    torso_delay_s: float = 0.05
    torso_duration_factor: float = 1.15
    """The torso moves for this multiple of the wrist's movement time."""


def generating_gaze_chains() -> dict[str, GazeChain]:
    """The chains the generator samples fixations from (the ground truth a fitted chain should recover)."""
    give = GazeChain(STATES_OF_ACTION["give"])
    give.initial_distribution_ = np.array([1.0, 0.0, 0.0])
    give.transition_matrix_ = np.array([[0.0, 0.65, 0.35], [0.05, 0.0, 0.95], [0.05, 0.95, 0.0]])
    give.dwell_log_mean_ = np.log([0.30, 0.32, 0.38])
    give.dwell_log_std_ = np.array([0.2, 0.3, 0.3])
    give.counts_ = np.zeros((3, 3))
    place = GazeChain(STATES_OF_ACTION["place"])
    place.initial_distribution_ = np.array([1.0, 0.0])
    place.transition_matrix_ = np.array([[0.0, 1.0], [0.0, 0.0]])
    place.dwell_log_mean_ = np.log([0.30, np.nan])
    place.dwell_log_std_ = np.array([0.2, np.nan])
    place.counts_ = np.zeros((2, 2))
    return {"give": give, "place": place}


def _direction(p: np.ndarray) -> tuple[float, float]:
    """Azimuth (positive left) and elevation (positive up) [rad] of ``p`` (3,) seen from the eyes."""
    d = p - np.array([0.0, 0.0, EYES_ABOVE_SHOULDERS_M])
    return float(np.arctan2(d[1], d[0])), float(np.arctan2(d[2], np.hypot(d[0], d[1])))


def _wrist_path(
    t: np.ndarray, start: np.ndarray, goal: np.ndarray, move_s: float, peak: float, bow: float, lift: float
):
    s = beta_progress(t / move_s, peak)
    delta = goal - start
    horizontal = np.array([delta[0], delta[1], 0.0])
    outward = np.array([delta[1], -delta[0], 0.0]) / max(np.linalg.norm(horizontal), 1e-9)
    if outward @ (0.5 * (start + goal)) < 0:  # bow away from the body's midline
        outward = -outward
    return (
        start[None, :]
        + s[:, None] * delta[None, :]
        + (bow * np.linalg.norm(delta) * bump(s))[:, None] * outward[None, :]
        + (lift * early_bump(s))[:, None] * np.array([0.0, 0.0, 1.0])[None, :]
    )


def _shift_sum(t: np.ndarray, shifts: list[tuple[float, float, float]]) -> np.ndarray:
    """Sum of smooth steps ``amplitude · I((t − start)/duration)`` (peak at 0.4 of each)."""
    out = np.zeros_like(t)
    for start, duration, amplitude in shifts:
        out += amplitude * beta_progress((t - start) / duration, 0.4)
    return out


def generate_trial(
    action: Action,
    rng: np.random.Generator,
    settings: GeneratorSettings,
    trial_id: str = "",
    seat_bearing_rad: float | None = None,
) -> Demonstration:
    """One demonstration of ``action`` drawn with ``rng``; ``seat_bearing_rad`` seats the partner
    anywhere on the arc (default: the side's seat)."""
    g = settings
    k = 0 if action.kind == "place" else 1
    targets = human_targets(action, seat_bearing_rad=seat_bearing_rad)
    move_s = g.move_duration_s[k] * float(np.exp(g.duration_cv * rng.standard_normal()))
    total_s = move_s + g.hold_s[k]
    t = np.arange(int(np.floor(total_s * g.sample_rate_hz)) + 1) / g.sample_rate_hz
    goal = targets.wrist_goal_m + rng.normal(0.0, g.endpoint_sd_m, 3)
    goal = targets.object_m + (goal - targets.object_m) * (1.0 + g.amplitude_cv * rng.standard_normal())
    peak = g.speed_peak_fraction[k] + g.speed_peak_sd * rng.standard_normal()
    curvature = float(np.exp(g.curvature_cv * rng.standard_normal()))
    wrist = _wrist_path(t, targets.object_m, goal, move_s, peak, g.lateral_bow * curvature, g.lift_m[k] * curvature)

    # torso: yaw with the target's eccentricity, forward lean, a little roll
    aim = goal if action.kind == "place" else targets.hand_m  # the spot, or the partner's hand
    bearing = float(np.arctan2(aim[1], aim[0]))
    gain = float(np.exp(g.torso_gain_cv * rng.standard_normal()))
    yaw = gain * g.torso_yaw_gain * bearing * (1.0 + abs(bearing) / g.torso_yaw_eccentricity_rad)
    torso_progress = beta_progress((t - g.torso_delay_s) / (g.torso_duration_factor * move_s), 0.45)
    pitch = gain * g.torso_pitch_rad[k]
    torso_ypr = np.column_stack([yaw, pitch, g.torso_roll_per_yaw * yaw])[0][None, :] * torso_progress[:, None]

    # gaze fixations, and the head's share of each gaze shift (relative to the torso)
    fixations = generating_gaze_chains()[action.kind].sample(total_s, rng)
    head_gain = np.array(g.head_gain) * float(np.exp(g.head_gain_sd * rng.standard_normal()))
    shifts_yaw: list[tuple[float, float, float]] = []
    shifts_pitch: list[tuple[float, float, float]] = []
    az0, el0 = _direction(targets.point_of(fixations[0].target))
    head_now = np.array(
        [
            head_share_rad(az0, g.head_threshold_rad, head_gain[0]),
            -head_share_rad(el0, g.head_threshold_rad, head_gain[1]),
        ]
    )
    start_pose = head_now.copy()
    for f in fixations[1:]:
        az, el = _direction(targets.point_of(f.target))
        az -= torso_ypr[-1, 0]  # relative to the torso where it ends: head + torso share the shift
        want = np.array(
            [
                head_share_rad(az, g.head_threshold_rad, head_gain[0]),
                -head_share_rad(el, g.head_threshold_rad, head_gain[1]),
            ]
        )
        step = want - head_now
        duration = g.head_duration_s[0] + g.head_duration_s[1] * float(np.rad2deg(np.linalg.norm(step)))
        shifts_yaw.append((f.start_s + g.head_delay_s, duration, float(step[0])))
        shifts_pitch.append((f.start_s + g.head_delay_s, duration, float(step[1])))
        head_now = want
    head_yaw = start_pose[0] + _shift_sum(t, shifts_yaw)
    head_pitch = start_pose[1] + _shift_sum(t, shifts_pitch)
    head_ypr = np.column_stack([head_yaw, head_pitch, g.head_roll_per_yaw * head_yaw])
    return Demonstration(
        action=action,
        sample_rate_hz=g.sample_rate_hz,
        wrist_m=wrist,
        head_xyzw=Q.from_euler_ypr(head_ypr),
        torso_xyzw=Q.from_euler_ypr(torso_ypr),
        fixations=tuple(Fixation(f.target, f.start_s, f.end_s) for f in fixations),
        trial_id=trial_id,
        source="generated",
        goal_m=goal,
        seat_bearing_rad=seat_bearing_of_side(action.side) if seat_bearing_rad is None else seat_bearing_rad,
    )


def generate_demonstrations(
    n_trials: int,
    seed: int,
    actions: tuple[Action, ...] = ALL_ACTIONS,
    settings: GeneratorSettings | None = None,
) -> list[Demonstration]:
    """``n_trials`` demonstrations of each action; the same ``seed`` gives the same list."""
    if n_trials < 1:
        raise ValueError(f"n_trials must be at least 1, got {n_trials}")
    settings = settings or GeneratorSettings()
    out = []
    for index, action in enumerate(actions):
        rng = np.random.default_rng([seed, index])
        out += [generate_trial(action, rng, settings, f"{action.key}-{seed}-{i:03d}") for i in range(n_trials)]
    return out
