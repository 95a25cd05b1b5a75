"""The goal-driven user's loop (``surrogate user --goal drink``): stimuli, intents and what it sees of
the room in, its gaze out on ``user/attention``.

What it sees is the simulator's ground truth (``truth/base``, ``truth/user_head``: where it sits
and faces): the user stands
in for a person in the room, so its bus role is ``user_standin``. It never reads the planner.
"""

from __future__ import annotations

import logging
import math
import threading
from typing import TYPE_CHECKING

from schemas.base import Message, Pose
from schemas.bci import Intent
from schemas.foxglove import PoseInFrame
from services.bus_api import Bus
from services.subscription import Received
from services.ticks import ticks
from services.user.behaviour import Gaze
from services.user.config import UserConfig
from services.user.gaze import GazeShift
from services.user.goal import GoalParams, GoalUser, RoomView

if TYPE_CHECKING:
    from services.user.main import AttentionPublisher, LatestOffer

log = logging.getLogger("surrogate.user")
TICK_S = 0.01


def yaw_of(pose: Pose) -> float:
    """Heading about +z [rad] of a pose's orientation."""
    q = pose.orientation
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def room_view(robot: PoseInFrame | None, head: PoseInFrame | None) -> RoomView | None:
    if robot is None or head is None:
        return None
    p, h = robot.pose.position, head.pose.position
    return RoomView((p.x, p.y), yaw_of(robot.pose), (h.x, h.y), yaw_of(head.pose))


def goal_user(cfg: UserConfig) -> GoalUser:
    shift = GazeShift(
        cfg.gaze_shift_s, cfg.gaze_jitter_s, min(0.2, cfg.gaze_shift_s), max(1.2, cfg.gaze_shift_s), cfg.seed
    )
    params = GoalParams(
        max_dwell_s=cfg.max_dwell_s,
        reaction_s=cfg.reaction_s,
        between_commands_s=cfg.between_commands_s,
        stop_within_m=cfg.stop_within_m,
        late_rate=cfg.late_rate,
        late_s=cfg.late_s,
        wrong_rate=cfg.wrong_rate,
        wrong_fixation_s=cfg.wrong_fixation_s,
    )
    return GoalUser(cfg.goal, shift, params, seed=cfg.seed + 7919)


def run_goal(
    bus: Bus, cfg: UserConfig, stop: threading.Event, offers: LatestOffer, publisher: AttentionPublisher
) -> None:
    """Pursue ``cfg.goal`` until stopped (``offers``/``publisher``: see :mod:`services.user.main`)."""
    user = goal_user(cfg)
    intents: list[Intent] = []
    lock = threading.Lock()

    def on_intent(item: Received[Message]) -> None:
        assert isinstance(item.message, Intent)
        with lock:
            intents.append(item.message)

    intent_sub = bus.subscribe("bci/intent", callback=on_intent)
    robot_sub = bus.subscribe("truth/{entity}", "base")
    head_sub = bus.subscribe("truth/{entity}", "user_head")
    log.info("pursuing the goal %r (late %.0f %%, wrong %.0f %% of commands)", cfg.goal,
             100 * cfg.late_rate, 100 * cfg.wrong_rate)  # fmt: skip
    start_s: float | None = None
    try:
        for tick in ticks(bus, TICK_S, stop, participant="user"):
            now_s = tick.stamp_ns * 1e-9
            offer = offers.get()
            if start_s is None and offer is not None:
                start_s = now_s + cfg.start_delay_s  # rest first: the decoder calibrates on rest
                log.info("goal %r from t = %.2f s", cfg.goal, start_s)
            if start_s is None or now_s < start_s:
                publisher.offer(Gaze(offer.set_id if offer else 0, None, "rest"), tick.stamp_ns)
                with lock:
                    intents.clear()
                continue
            with lock:
                pending, intents[:] = list(intents), []
            for intent in pending:
                user.on_intent(intent, now_s)
            robot, head = robot_sub.latest(), head_sub.latest()
            view = room_view(
                robot.message if robot is not None else None,  # type: ignore[arg-type]
                head.message if head is not None else None,  # type: ignore[arg-type]
            )
            publisher.offer(user.update(now_s, offer, view), tick.stamp_ns)
    finally:
        for sub in (intent_sub, robot_sub, head_sub):
            sub.close()
