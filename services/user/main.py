"""``surrogate user``: the simulated user.

Follows the ``script`` of ``--scenario`` on sim time: for each command it finds the matching
stimulus in the latest ``ui/stimuli``, shifts gaze to it (~0.5 s, seeded jitter), dwells until the
decoder's ``bci/intent`` selects it (or gives up), looks away, rests where the script says.
Publishes what it attends on ``user/attention`` (ground truth for the BCI) on every change and at
``--publish-rate-hz``. ``--keys``: a person attends stimuli with keys 1-9 (0 rests, q quits).
``--goal drink|raise-arm``: no script; the user pursues the goal (:mod:`services.user.goal`,
:mod:`services.user.goal_loop`), seeing the room through ground truth.
"""

from __future__ import annotations

import logging
import os
import select
import sys
import threading
from collections.abc import Callable

from schemas.base import Message
from schemas.bci import Attention, Intent, StimulusSet
from services.bus_api import Bus
from services.clock import SimClock
from services.runtime import service_main
from services.subscription import Received
from services.ticks import ticks
from services.ui.stimulus_file import ScenarioError
from services.user.behaviour import BehaviourParams, Gaze, SimulatedUser
from services.user.config import UserConfig
from services.user.gaze import GazeShift
from services.user.keys import QUIT_KEYS, KeyChoiceError, key_help, stimulus_for_key
from services.user.script import load_script

log = logging.getLogger("surrogate.user")
TICK_S = 0.01
"""The behaviour advances every 10 ms of sim time."""


class LatestOffer:
    """The newest valid ``ui/stimuli`` (invalid ones are rejected by the subscription, logged)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.offer: StimulusSet | None = None
        self.first_seen_ns: int | None = None

    def __call__(self, item: Received[Message]) -> None:
        msg = item.message
        assert isinstance(msg, StimulusSet)
        with self._lock:
            if self.offer is None or msg.set_id != self.offer.set_id:
                log.info(
                    "stimulus set %d: %s", msg.set_id, ", ".join(f"{s.id} {s.frequency_hz:g} Hz" for s in msg.stimuli)
                )
            if self.first_seen_ns is None:
                self.first_seen_ns = msg.header.stamp_ns
            self.offer = msg

    def get(self) -> StimulusSet | None:
        with self._lock:
            return self.offer


class AttentionPublisher:
    """Publishes the gaze on change and whenever ``period_ns`` of sim time has passed."""

    def __init__(self, bus: Bus, period_ns: int) -> None:
        self._bus = bus
        self._pub = bus.publisher("user/attention")
        self._period_ns = period_ns
        self._last: tuple[int, str, str] | None = None
        self._last_ns = -(1 << 62)

    def ready(self) -> None:
        self._bus.ready()

    def offer(self, gaze: Gaze, now_ns: int) -> None:
        stimulus = gaze.stimulus
        state = (gaze.set_id, stimulus.id if stimulus else "", gaze.intention)
        if state == self._last and now_ns - self._last_ns < self._period_ns and now_ns >= self._last_ns:
            return
        if state[:2] != (self._last or (None, None))[:2]:
            log.info(
                "attending %s (%s)",
                f"{stimulus.id} {stimulus.frequency_hz:g} Hz" if stimulus else "nothing",
                gaze.intention,
            )
        self._pub.publish(
            Attention(
                header=self._pub.header(now_ns),
                set_id=gaze.set_id,
                stimulus_id=state[1],
                frequency_hz=stimulus.frequency_hz if stimulus else 0.0,
                intention=gaze.intention,
            )
        )
        self._last, self._last_ns = state, now_ns


def run_script(
    bus: Bus,
    cfg: UserConfig,
    stop: threading.Event,
    offers: LatestOffer,
    publisher: AttentionPublisher,
) -> None:
    try:
        steps = load_script(cfg.scenario)
    except ScenarioError as exc:
        log.error("no script to follow, resting: %s", exc)
        steps = []
    shift = GazeShift(
        cfg.gaze_shift_s,
        cfg.gaze_jitter_s,
        min_s=min(0.2, cfg.gaze_shift_s),
        max_s=max(1.2, cfg.gaze_shift_s),
        seed=cfg.seed,
    )
    params = BehaviourParams(
        cfg.max_dwell_s, cfg.reaction_s, cfg.between_commands_s, cfg.target_wait_s, cfg.look_away_on_intent
    )
    user = SimulatedUser(steps, shift, params)
    intents: list[Intent] = []
    intents_lock = threading.Lock()

    def on_intent(item: Received[Message]) -> None:
        assert isinstance(item.message, Intent)
        with intents_lock:
            intents.append(item.message)

    intent_sub = bus.subscribe("bci/intent", callback=on_intent)
    start_ns: int | None = None
    try:
        for tick in ticks(bus, TICK_S, stop, participant="user"):
            now_ns = tick.stamp_ns
            offer = offers.get()
            if start_ns is None:
                if offer is None:  # nothing to look at yet: rest until the ui is up
                    publisher.offer(Gaze(0, None, "rest"), now_ns)
                    continue
                start_ns = now_ns + int(cfg.start_delay_s * 1e9)
                log.info("script of %d steps from %s starts at t = %.2f s", len(steps), cfg.scenario, start_ns * 1e-9)
            with intents_lock:
                pending, intents[:] = list(intents), []
            for intent in pending:
                user.on_intent(intent, now_ns * 1e-9)
            if now_ns >= start_ns:
                gaze = user.update(now_ns * 1e-9, offer)
            else:
                gaze = Gaze(offer.set_id if offer else 0, None, "rest")
            publisher.offer(gaze, now_ns)
            if user.done and cfg.exit_when_done:
                recognised = sum(o.selected_s is not None for o in user.outcomes)
                log.info("script done: %d of %d commands selected by the decoder", recognised, len(user.outcomes))
                return
    finally:
        intent_sub.close()


def read_key_stream() -> Callable[[float], str | None]:
    """A reader of single key presses from the terminal (cbreak mode), or of lines from a pipe."""
    stream = sys.stdin
    if stream.isatty():
        import atexit
        import termios
        import tty

        fd = stream.fileno()
        saved = termios.tcgetattr(fd)
        tty.setcbreak(fd)
        atexit.register(termios.tcsetattr, fd, termios.TCSADRAIN, saved)

        def read_tty(timeout: float) -> str | None:
            ready, _, _ = select.select([fd], [], [], timeout)
            return os.read(fd, 1).decode(errors="replace") if ready else None

        return read_tty

    def read_line(timeout: float) -> str | None:
        ready, _, _ = select.select([stream], [], [], timeout)
        if not ready:
            return None
        line = stream.readline()
        return "q" if line == "" else (line.strip()[:1] or " ")

    return read_line


def run_keys(stop: threading.Event, clock: SimClock, offers: LatestOffer, publisher: AttentionPublisher) -> None:
    publisher.ready()
    read_key = read_key_stream()
    gaze = Gaze(0, None, "rest")
    shown_set: int | None = None
    while not stop.is_set():
        offer = offers.get()
        if offer is not None and offer.set_id != shown_set:
            shown_set = offer.set_id
            print(f"set {offer.set_id}: {key_help(offer.stimuli)}", file=sys.stderr, flush=True)
            if gaze.stimulus is not None and gaze.stimulus not in offer.stimuli:
                gaze = Gaze(offer.set_id, None, "rest")
        key = read_key(0.05)
        if key is not None:
            if key in QUIT_KEYS:
                return
            try:
                stimulus = stimulus_for_key(key, offer.stimuli if offer else [])
            except KeyChoiceError as exc:
                print(exc, file=sys.stderr, flush=True)
            else:
                gaze = Gaze(offer.set_id if offer else 0, stimulus, f"key {key.strip() or '0'}")
        if clock.started:
            publisher.offer(gaze, clock.now_ns())


def run(bus: Bus, cfg: UserConfig, stop: threading.Event) -> None:
    clock = bus.sim_clock()
    offers = LatestOffer()
    stimuli_sub = bus.subscribe("ui/stimuli", callback=offers)
    publisher = AttentionPublisher(bus, int(1e9 / cfg.publish_rate_hz))
    try:
        if cfg.keys:
            run_keys(stop, clock, offers, publisher)
        elif cfg.goal:
            from services.user.goal_loop import run_goal

            run_goal(bus, cfg, stop, offers, publisher)
        else:
            run_script(bus, cfg, stop, offers, publisher)
    finally:
        stimuli_sub.close()


def main(argv: list[str] | None = None) -> int:
    return service_main("user", UserConfig, run, argv, description=__doc__, role="user_standin")


if __name__ == "__main__":
    sys.exit(main())
