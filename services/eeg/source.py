"""What the rest of the stack needs from an EEG source, whether synthetic or a real amplifier.

:class:`services.eeg.synthesizer.EegSynthesizer` implements it, paced by the sim clock
(:class:`services.eeg.main.EegService`), and so does :class:`services.lsl.inlet_source.LslEegSource`,
an amplifier's Lab Streaming Layer stream paced by the device: there ``read(n)`` returns samples
already received (``available()`` says how many, up to the next gap) and ``next_sample`` jumps
forward over a gap in the stream (:class:`services.eeg.lsl_service.LslEegService` publishes it).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class EegSource(Protocol):
    """A contiguous stream of multichannel EEG in µV."""

    @property
    def channel_names(self) -> tuple[str, ...]: ...

    @property
    def sample_rate_hz(self) -> float: ...

    @property
    def next_sample(self) -> int:
        """Index (since the stream began) of the first sample the next :meth:`read` returns."""
        ...

    def read(self, n_samples: int) -> np.ndarray:
        """The next ``n_samples``, shape (n_channels, n_samples) [µV], contiguous with the last read."""
        ...
