"""Per-key decimation: record at most so many messages per second of sim time on chosen keys.

``--decimate 'sim/camera/*=5'`` keeps, on every key the pattern matches, the first message in
each 200 ms slot of its header stamp (sim time; receive time for messages without a header) and
skips the rest. Slots are fixed on the time axis (``stamp // period``), so keys published with
the same stamps (a camera's colour, depth and calibration) keep the same instants, a frame stays
complete, and two runs in lockstep keep the same messages. When time goes backwards (a replay
loop, a restarted sim) the next message is kept and slots start again from it.

Decimation is a choice, not a loss: skipped messages are counted per key (``decimated_per_key``
in the recording summary) and never make ``surrogate record`` exit non-zero.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Mapping

from schemas.registry import TOPICS, split_namespace
from services.key_match import key_matches

_PLACEHOLDER = re.compile(r"\{[a-z_]+\}")


def parse_decimation(pairs: Iterable[str]) -> dict[str, float]:
    """``["sim/camera/*=5"]`` → ``{"sim/camera/*": 5.0}``; a bad entry raises ``ValueError`` naming it."""
    out: dict[str, float] = {}
    for pair in pairs:
        pattern, sep, rate = pair.partition("=")
        pattern = pattern.strip().strip("/")
        try:
            hz = float(rate)
        except ValueError:
            hz = float("nan")
        if not sep or not pattern or not hz > 0 or hz == float("inf"):
            raise ValueError(f"decimate {pair!r} is not KEY_EXPR=HZ with HZ > 0 (e.g. 'sim/camera/*=5')")
        check_pattern(pattern)
        out[pattern] = hz
    return out


def check_pattern(pattern: str) -> None:
    """Refuse a key expression that matches no registry key (a typo would decimate nothing)."""
    for t in TOPICS:
        if key_matches(pattern, t.name) or key_matches(pattern, _PLACEHOLDER.sub("*", t.name)):
            return
        if t.placeholder and key_matches(_PLACEHOLDER.sub("*", t.name), pattern):
            return
    raise ValueError(f"decimate pattern {pattern!r} matches no key of the registry (see docs/topics.md)")


class Decimator:
    """Decides, message by message, whether a key's message is recorded.

    ``rules``: relative key expression → at most this many messages per second of sim time [Hz];
    the first rule that matches a key applies.
    """

    def __init__(self, rules: Mapping[str, float], namespace: str) -> None:
        self.rules = dict(rules)
        self.namespace = namespace
        self.skipped: Counter[str] = Counter()
        """Key → messages not recorded because of its rule."""
        self._period_ns: dict[str, int | None] = {}
        self._last_slot: dict[str, int] = {}

    def keep(self, key: str, stamp_ns: int) -> bool:
        """Whether the message on ``key`` (full key) stamped ``stamp_ns`` [ns] is recorded."""
        period = self._period_ns.get(key, -1)
        if period == -1:
            period = self._period_ns[key] = self._period_for(key)
        if period is None:
            return True
        slot = stamp_ns // period
        last = self._last_slot.get(key)
        if last is not None and last == slot:
            self.skipped[key] += 1
            return False
        self._last_slot[key] = slot  # a new slot, or time went backwards: keep and start again
        return True

    def _period_for(self, key: str) -> int | None:
        relative = split_namespace(key, self.namespace)
        if relative is None:
            return None
        for pattern, hz in self.rules.items():
            if key_matches(pattern, relative):
                return max(1, round(1e9 / hz))
        return None
