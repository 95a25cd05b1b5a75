"""Which columns of an amplifier's stream feed the decoder's montage, and how to scale them to µV."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

MICROVOLTS_PER_UNIT: dict[str, float] = {
    "microvolts": 1.0,
    "microvolt": 1.0,
    "uv": 1.0,
    "µv": 1.0,
    "μv": 1.0,
    "millivolts": 1e3,
    "millivolt": 1e3,
    "mv": 1e3,
    "volts": 1e6,
    "volt": 1e6,
    "v": 1e6,
}
"""LSL's ``unit`` strings (XDF meta-data convention: ``microvolts``) and their factor to µV."""


class ChannelSelectionError(ValueError):
    """The stream cannot feed the montage: a channel is missing or its unit is unknown."""


def pick_channels(
    stream_labels: Sequence[str | None], montage: Sequence[str], stream_name: str = "the stream"
) -> np.ndarray:
    """Column of ``stream_labels`` for each montage channel, in montage order (labels compared
    case-insensitively); raises :class:`ChannelSelectionError` naming every missing channel."""
    by_label: dict[str, int] = {}
    for column, label in enumerate(stream_labels):
        if label:
            by_label.setdefault(label.strip().lower(), column)
    missing = [name for name in montage if name.lower() not in by_label]
    if missing:
        available = [label for label in stream_labels if label]
        raise ChannelSelectionError(
            f"{stream_name} lacks channels {missing} of the montage {list(montage)}; it streams {available}"
            + (" (no channel labels in its description)" if not available else "")
        )
    return np.array([by_label[name.lower()] for name in montage], dtype=int)


def microvolt_factors(
    units: Sequence[str | None] | None, columns: np.ndarray, stream_name: str = "the stream"
) -> np.ndarray:
    """Factor to µV for each picked column; a missing unit is taken as µV, an unknown one is an error."""
    factors = []
    for column in columns:
        unit = (units[column] if units is not None and column < len(units) else None) or "microvolts"
        key = unit.strip().lower()
        if key not in MICROVOLTS_PER_UNIT:
            raise ChannelSelectionError(
                f"{stream_name}: channel {int(column)} has unit {unit!r}; expected one of {sorted(MICROVOLTS_PER_UNIT)}"
            )
        factors.append(MICROVOLTS_PER_UNIT[key])
    return np.array(factors)
