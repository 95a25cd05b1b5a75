"""``surrogate lsl-out``: the bus's EEG and BCI events as Lab Streaming Layer streams, so the field's
tools (OpenViBE, BCI2000, MNE-LSL, LabRecorder) can watch any part of the loop or replace it.

Streams (names ``PREFIX-*``, default prefix ``surrogate``; source ids the same):

| stream | type | content |
|---|---|---|
| ``surrogate-eeg`` | ``EEG`` | ``bci/eeg``: float32, one channel per montage site (labels, unit ``microvolts``, type ``EEG`` in the description), nominal 256 Hz |
| ``surrogate-stimuli`` | ``Markers`` | ``ui/stimuli``: one string sample per new stimulus set, the message's JSON |
| ``surrogate-attention`` | ``Markers`` | ``user/attention``: one per change of attended stimulus, JSON |
| ``surrogate-intent`` | ``Markers`` | ``bci/intent``: one per intent, JSON |

Every marker is the message exactly as on the bus (``model_dump_json``: ``stimulus_id``,
``header.stamp_ns``, ...), so a reader needs no other convention.

Time. LSL timestamps are sim time shifted by one constant: ``t_lsl = t_sim + offset``, fixed at
start-up as ``offset = pylsl.local_clock() - t_sim_now`` (the newest sim-clock reading advanced by
the wall time since it arrived; the bridge waits for the clock before it creates its streams) and
written into every stream's description as ``desc/surrogate/lsl_minus_sim_s``, so a reader (and
``surrogate eeg --source lsl``) maps timestamps back onto sim time exactly. Intervals in LSL time
are intervals in sim time; a marker and the EEG sample at the same sim time carry the same LSL
timestamp; EEG sample ``j`` of a chunk stamped ``s`` is at ``s + j / fs + offset``. At real-time
factor 1 LSL time also tracks ``local_clock()``. The bridge reads ``user/attention`` (evaluation-only ground
truth), so it runs with the ``evaluator`` role.
"""

from __future__ import annotations

import logging
import threading
import time

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from schemas.base import Message
from schemas.bci import Attention, EegChunk, Intent, StimulusSet
from schemas.registry import topic
from services.bus_api import Bus
from services.clock import SimClock
from services.eeg.montage import CHANNEL_NAMES
from services.runtime import service_main
from services.subscription import Received

log = logging.getLogger("surrogate.lsl_out")
MARKER_KEYS: dict[str, str] = {
    "stimuli": topic("ui/stimuli").name,
    "attention": topic("user/attention").name,
    "intent": topic("bci/intent").name,
}
"""Marker stream suffix -> the key it carries."""


class LslOutConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    name_prefix: str = Field(
        "surrogate", min_length=1, description="LSL stream names are PREFIX-eeg, PREFIX-intent, ..."
    )
    channels: str = Field(",".join(CHANNEL_NAMES), description="EEG stream channel labels, comma-separated, in order")
    sample_rate_hz: float = Field(256.0, gt=0, description="nominal rate of the EEG stream [Hz]")


OFFSET_FIELD = ("surrogate", "lsl_minus_sim_s")
"""Where a stream's description carries ``t_lsl - t_sim`` [s] (``desc/surrogate/lsl_minus_sim_s``)."""


def _describe_offset(info: object, offset_s: float) -> None:
    info.desc().append_child(OFFSET_FIELD[0]).append_child_value(OFFSET_FIELD[1], repr(offset_s))  # type: ignore[attr-defined]


def eeg_stream_info(name: str, channels: list[str], sample_rate_hz: float, offset_s: float) -> object:
    import pylsl

    info = pylsl.StreamInfo(name, "EEG", len(channels), sample_rate_hz, pylsl.cf_float32, name)
    info.set_channel_labels(channels)
    info.set_channel_units(["microvolts"] * len(channels))
    info.set_channel_types(["EEG"] * len(channels))
    info.desc().append_child_value("manufacturer", "Surrogate")
    _describe_offset(info, offset_s)
    return info


def marker_stream_info(name: str, key: str, offset_s: float) -> object:
    import pylsl

    info = pylsl.StreamInfo(name, "Markers", 1, pylsl.IRREGULAR_RATE, pylsl.cf_string, name)
    info.desc().append_child_value("key", key)
    info.desc().append_child_value("encoding", "json")
    _describe_offset(info, offset_s)
    return info


class LslOut:
    """Outlets created at start; messages pushed from the bus's delivery thread as they arrive."""

    def __init__(self, bus: Bus, cfg: LslOutConfig, offset_s: float) -> None:
        import pylsl

        self._pylsl = pylsl
        self.channels = [c.strip() for c in cfg.channels.split(",") if c.strip()]
        if not self.channels:
            raise ValueError("--channels is empty")
        self.sample_rate_hz = cfg.sample_rate_hz
        self.offset_s = offset_s
        self.eeg_outlet = pylsl.StreamOutlet(
            eeg_stream_info(f"{cfg.name_prefix}-eeg", self.channels, cfg.sample_rate_hz, offset_s)
        )
        self.marker_outlets = {
            suffix: pylsl.StreamOutlet(marker_stream_info(f"{cfg.name_prefix}-{suffix}", key, offset_s))
            for suffix, key in MARKER_KEYS.items()
        }
        self._last_set_id: int | None = None
        self._last_attended: str | None = None
        self.pushed = {"eeg": 0, **dict.fromkeys(MARKER_KEYS, 0)}
        self.dropped = 0
        self._subs = [
            bus.subscribe("bci/eeg", callback=self._on_eeg),
            bus.subscribe("ui/stimuli", callback=self._on_marker("stimuli")),
            bus.subscribe("user/attention", callback=self._on_marker("attention")),
            bus.subscribe("bci/intent", callback=self._on_marker("intent")),
        ]

    def lsl_time(self, sim_s: float) -> float:
        """LSL timestamp of sim time ``sim_s`` [s]."""
        return sim_s + self.offset_s

    def _on_eeg(self, item: Received[Message]) -> None:
        msg = item.message
        assert isinstance(msg, EegChunk)
        if sorted(msg.channel_names) != sorted(self.channels) or msg.sample_rate_hz != self.sample_rate_hz:
            self.dropped += 1
            log.warning(
                "bci/eeg chunk %d: channels %s at %g Hz; the LSL stream carries %s at %g Hz: dropped",
                msg.header.seq,
                msg.channel_names,
                msg.sample_rate_hz,
                self.channels,
                self.sample_rate_hz,
            )
            return
        rows = [msg.channel_names.index(c) for c in self.channels]
        data = np.asarray(msg.data, dtype=np.float32)[rows].T  # (n_samples, n_channels)
        t0 = self.lsl_time(msg.header.stamp_ns * 1e-9)
        stamps = (t0 + np.arange(data.shape[0]) / msg.sample_rate_hz).tolist()
        self.eeg_outlet.push_chunk(np.ascontiguousarray(data), stamps)
        self.pushed["eeg"] += data.shape[0]

    def _on_marker(self, suffix: str):  # type: ignore[no-untyped-def]
        def push(item: Received[Message]) -> None:
            msg = item.message
            if isinstance(msg, StimulusSet):
                if msg.set_id == self._last_set_id:
                    return  # the once-a-second re-send of the set on display
                self._last_set_id = msg.set_id
            elif isinstance(msg, Attention):
                if msg.stimulus_id == self._last_attended:
                    return
                self._last_attended = msg.stimulus_id
            else:
                assert isinstance(msg, Intent)
            stamp = self.lsl_time(msg.header.stamp_ns * 1e-9)  # type: ignore[attr-defined]
            self.marker_outlets[suffix].push_sample([msg.model_dump_json()], stamp)
            self.pushed[suffix] += 1

        return push

    def close(self) -> None:
        for sub in self._subs:
            sub.close()


def sim_now_s(clock: SimClock) -> float:
    """The newest sim-clock reading advanced by the wall time since it arrived (at most 50 ms: a
    clock that says nothing for longer is paused, not running) [s]."""
    since = time.monotonic() - (clock.last_wall_s or time.monotonic())
    ahead = min(max(0.0, since), 0.05) * clock.real_time_factor
    return clock.now_s() + ahead


def run(bus: Bus, cfg: LslOutConfig, stop: threading.Event) -> None:
    import pylsl

    clock = bus.sim_clock()
    while not clock.wait_started(timeout=5.0):
        log.info("waiting for the sim clock (sim/clock) before creating the LSL streams")
        if stop.is_set():
            return
    offset_s = pylsl.local_clock() - sim_now_s(clock)
    bridge = LslOut(bus, cfg, offset_s)
    log.info("LSL time = sim time + %.6f s", offset_s)
    bus.ready()  # outlets and subscriptions exist: the liveliness token may appear
    log.info(
        "LSL streams %s-eeg (%d channels, %g Hz) and %s",
        cfg.name_prefix,
        len(bridge.channels),
        cfg.sample_rate_hz,
        ", ".join(f"{cfg.name_prefix}-{s}" for s in MARKER_KEYS),
    )
    try:
        while not stop.wait(5.0):
            log.debug("pushed %s, dropped %d", bridge.pushed, bridge.dropped)
    finally:
        bridge.close()
        log.info("pushed %s, dropped %d", bridge.pushed, bridge.dropped)


def main(argv: list[str] | None = None) -> int:
    return service_main("lsl_out", LslOutConfig, run, argv, description=__doc__, role="evaluator")


if __name__ == "__main__":
    import sys

    sys.exit(main())
