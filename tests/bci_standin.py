"""A stand-in for the eeg and ssvep services in online-evaluation tests: an oracle decoder.

``python tests/bci_standin.py eeg`` only holds the ``eeg`` liveliness token;
``python tests/bci_standin.py ssvep --delay-s 1.5`` publishes, for every gaze arrival on
``user/attention``, the matching ``bci/intent`` ``delay_s`` of sim time later if the user still
attends it. It lets the evaluation's plumbing be tested across real processes without the real
synthesizer and decoder.
"""

from __future__ import annotations

import sys
import threading

from pydantic import BaseModel, Field

from schemas.base import Message
from schemas.bci import Attention, Intent, StimulusSet
from services.bus_api import Bus
from services.runtime import service_main
from services.subscription import Received
from services.ticks import ticks


class StandinConfig(BaseModel):
    delay_s: float = Field(default=1.5, gt=0)


def run_ssvep(bus: Bus, cfg: StandinConfig, stop: threading.Event) -> None:
    pub = bus.publisher("bci/intent")
    offers: dict[int, StimulusSet] = {}
    state: dict[str, object] = {"attending": "", "due_ns": None, "set_id": 0}
    lock = threading.Lock()

    def on_stimuli(item: Received[Message]) -> None:
        assert isinstance(item.message, StimulusSet)
        offers[item.message.set_id] = item.message

    def on_attention(item: Received[Message]) -> None:
        msg = item.message
        assert isinstance(msg, Attention)
        with lock:
            if msg.stimulus_id != state["attending"]:
                state["attending"], state["set_id"] = msg.stimulus_id, msg.set_id
                state["due_ns"] = msg.header.stamp_ns + int(cfg.delay_s * 1e9) if msg.stimulus_id else None

    subs = [bus.subscribe("ui/stimuli", callback=on_stimuli), bus.subscribe("user/attention", callback=on_attention)]
    for tick in ticks(bus, 0.01, stop, participant="ssvep"):
        with lock:
            due, sid, set_id = state["due_ns"], str(state["attending"]), int(state["set_id"])  # type: ignore[call-overload]
            if due is None or tick.stamp_ns < int(due):  # type: ignore[call-overload]
                continue
            state["due_ns"] = None
        offer = offers.get(set_id)
        stimulus = next((s for s in offer.stimuli if s.id == sid), None) if offer else None
        if stimulus is not None:
            pub.publish(
                Intent(
                    header=pub.header(tick.stamp_ns),
                    set_id=set_id,
                    stimulus_id=sid,
                    frequency_hz=stimulus.frequency_hz,
                    kind=stimulus.kind,
                    target=stimulus.target,
                    confidence=1.0,
                    decoder="oracle",
                )
            )
    for sub in subs:
        sub.close()


def run_eeg(bus: Bus, cfg: StandinConfig, stop: threading.Event) -> None:
    for _ in ticks(bus, 0.01, stop, participant="eeg"):  # a lockstep participant with nothing to say
        pass


if __name__ == "__main__":
    role, rest = sys.argv[1], sys.argv[2:]
    # an oracle reads user/attention: ground truth, so it runs as the user's stand-in
    sys.exit(service_main(role, StandinConfig, run_ssvep if role == "ssvep" else run_eeg, rest, role="user_standin"))
