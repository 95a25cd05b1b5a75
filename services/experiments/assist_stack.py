"""The stack of one drink or raise-arm run (seed 001, V) on the experiment harness, and its seeds.

Every service its own process, in lockstep (the sim is the master and waits for every
participant at every tick), recorded to MCAP:

    sim (planar base, the run's user seat and robot start) · camera · vision (marker, and
    whatever ``--detectors`` adds) · ui --planner · user --goal (ground truth: it stands in for a
    person) · eeg (the run's subject, typical preset) · ssvep · planner · walking --planar ·
    limb --limb arm · limb --limb head · limb --limb eyes (look goals)

The simulated user reaches the planner only through gaze → EEG → decoder → intent.

**Seeds.** A run's seed draws the user's seat (a shift of up to ``seat_jitter_m`` and a turn of up
to ``seat_jitter_deg`` from ``sim.layout.USER_SEAT``), the robot's start (the task's start stance
shifted and turned likewise) and the EEG subject (``subject_offset + seed``: development seeds
0-99 are subjects the decoder defaults were tuned on; ``--seeds 1000-1019`` are hold-out subjects,
the figures to report).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from services.experiments.harness import RunSpec, service
from services.supervisor.stack import ServiceSpec
from sim import layout as L

TASK_OF_EXPERIMENT = {"drink": "drink", "raise-arm": "raise_arm"}
START_STANCES = {"drink": L.DRINK_START, "raise-arm": L.Stance(0.5, 1.0, 0.0)}
"""The drink starts at the desk (the can within reach and in the camera's view once the head looks
down, ``sim.layout.DRINK_START``); raise-arm in the room, clear of the desk
(targeted navigation does not avoid obstacles, as in the paper: a start at (0.6, 0.2) walked the
robot into the desk's corner), the user about 30° to its left."""
PARTICIPANTS = ("camera", "vision", "ui", "user", "eeg", "ssvep", "planner", "walking", "arm", "head", "eyes")
LOOK_PERIOD_S = 0.02
"""The head and eyes controllers hold ``look`` goals only here: 50 Hz of sim time is smooth enough
for a second-order approach capped at 1 rad/s, and a quarter of the lockstep round-trips of 200 Hz."""


@dataclass(frozen=True)
class RunSeeds:
    seed: int
    user_seat: L.Stance
    robot_start: L.Stance
    subject_seed: int


@dataclass(frozen=True)
class AssistOptions:
    """What every run of an experiment shares (the CLI's flags)."""

    experiment: str
    out_dir: Path
    seat_jitter_m: float = 0.15
    seat_jitter_deg: float = 15.0
    start_jitter_m: float = 0.05
    start_jitter_deg: float = 20.0
    decoder: str = "fbcca"
    rest_calibration_s: float = 20.0
    detectors: str = "marker"
    slam: bool = False
    late_rate: float = 0.05
    wrong_rate: float = 0.05
    sim_timeout_s: float = 240.0
    """A run that has not ended (done or failed) after this much sim time fails with ``timeout``."""
    style: str = "minimum_jerk"
    camera_rate_hz: float = 7.5
    """Head camera frames per second of sim time (sim ``--camera-rate-hz`` and camera ``--rate-hz``):
    half the default 15, since rendering and vision take most of a lockstep run's CPU and vision
    keeps up with about 2 frames a second of wall time anyway."""
    comfort_radius_m: float | None = None
    desired_distance_m: float | None = None


def seeds_of(seed: int, opts: AssistOptions) -> RunSeeds:
    rng = np.random.default_rng([seed, 1])
    seat, start = L.USER_SEAT, START_STANCES[opts.experiment]

    def jitter(stance: L.Stance, metres: float, degrees: float) -> L.Stance:
        dx, dy = rng.uniform(-metres, metres, 2)
        turn = math.radians(float(rng.uniform(-degrees, degrees)))
        return L.Stance(round(stance.x + float(dx), 4), round(stance.y + float(dy), 4), round(stance.yaw + turn, 4))

    return RunSeeds(
        seed,
        jitter(seat, opts.seat_jitter_m, opts.seat_jitter_deg),
        jitter(start, opts.start_jitter_m, opts.start_jitter_deg),
        subject_seed=seed,
    )


def run_spec(run: RunSeeds, opts: AssistOptions) -> RunSpec:
    s, u = run.robot_start, run.user_seat
    sim = service("surrogate", "sim", "--lockstep", "--lockstep-wait-for", ",".join(PARTICIPANTS), "--rtf", "0",
                  "--base-mode", "planar", "--robot-x", str(s.x), "--robot-y", str(s.y), "--robot-yaw", str(s.yaw),
                  "--user-x", str(u.x), "--user-y", str(u.y), "--user-yaw", str(u.yaw),
                  "--camera-rate-hz", str(opts.camera_rate_hz),
                  "--lockstep-timeout-s", "60", depends_on=("router", "recorder", *PARTICIPANTS))  # fmt: skip
    planner = ["surrogate", "planner", "--task", TASK_OF_EXPERIMENT[opts.experiment]]
    if opts.comfort_radius_m is not None:
        planner += ["--comfort-radius-m", str(opts.comfort_radius_m)]
    if opts.desired_distance_m is not None:
        planner += ["--desired-distance-m", str(opts.desired_distance_m)]
    seed = str(run.seed)
    services: dict[str, ServiceSpec] = {
        "camera": service("surrogate", "camera", "--noise-seed", seed, "--rate-hz", str(opts.camera_rate_hz)),
        "vision": service("surrogate", "vision", "--detectors", opts.detectors, *([] if opts.slam else ["--no-slam"])),
        "ui": service("surrogate", "ui", "--planner", "--view-rate-hz", "5"),
        "user": service(
            "surrogate",
            "user",
            "--goal",
            opts.experiment,
            "--seed",
            seed,
            "--start-delay-s",
            str(opts.rest_calibration_s + 2.0),
            "--late-rate",
            str(opts.late_rate),
            "--wrong-rate",
            str(opts.wrong_rate),
        ),
        "eeg": service(
            "surrogate", "eeg", "--subject-seed", str(run.subject_seed), "--session-seed", seed, "--preset", "typical"
        ),
        "ssvep": service(
            "surrogate",
            "ssvep",
            "--rest-calibration-s",
            str(opts.rest_calibration_s),
            *([] if opts.decoder == "fbcca" else ["--decoder", opts.decoder]),
        ),
        "planner": service(*planner),
        "walking": service("surrogate", "walking", "--planar"),
        "arm": service("surrogate", "limb", "--limb", "arm", ready_timeout_s=180.0),
        "head": service("surrogate", "limb", "--limb", "head", "--period-s", str(LOOK_PERIOD_S), ready_timeout_s=180.0),
        "eyes": service("surrogate", "limb", "--limb", "eyes", "--period-s", str(LOOK_PERIOD_S), ready_timeout_s=180.0),
        "sim": sim,
    }
    name = f"{opts.experiment.replace('-', '_')}_seed{run.seed}"
    return RunSpec(name=name, services=services, out_dir=opts.out_dir, wall_timeout_s=4 * 3600.0)
