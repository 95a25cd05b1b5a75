"""What the online SSVEP decoder can be: the decoders by name, which need a calibrated model, and
:class:`OnlineDecoderConfig` (window, hop, rest normalisation, decision rule, the lone-stimulus
threshold). :mod:`services.ssvep.online` runs it."""

from __future__ import annotations

from dataclasses import dataclass, field

from services.ssvep.decision import DecisionConfig

ONLINE_DECODERS = ("fbcca", "cca", "etrca", "etrca+fbcca", "tdca", "tdca+fbcca")
CALIBRATED_DECODERS = ("etrca", "etrca+fbcca", "tdca", "tdca+fbcca")
"""Decoders that need a model file from ``surrogate ssvep calibrate`` (``--method`` the part before ``+``)."""
HYBRID_DECODERS = ("etrca+fbcca", "tdca+fbcca")
"""A calibrated template decoder on nested tails of the window plus filter-bank CCA, z-scores combined."""
TEMPLATE_DECODERS = tuple(d for d in CALIBRATED_DECODERS if d not in HYBRID_DECODERS)
"""A calibrated template decoder alone, on windows of its model's length."""
DEFAULT_REST_REFIT_S: dict[str, float] = {
    "fbcca": 0.0,
    "cca": 0.0,
    "etrca": 0.0,
    "etrca+fbcca": 5.0,
    "tdca": 0.0,
    "tdca+fbcca": 5.0,
}
"""Each decoder's default ``rest_refit_s`` (the combined decoders were tuned with refitting; the others without)."""


def calibration_method(decoder: str) -> str:
    """The ``surrogate ssvep calibrate --method`` a calibrated decoder's model file comes from."""
    if decoder not in CALIBRATED_DECODERS:
        raise ValueError(f"decoder {decoder!r} needs no calibration")
    return decoder.split("+")[0]


@dataclass(frozen=True)
class OnlineDecoderConfig:
    channel_names: tuple[str, ...] = ("PO7", "PO3", "POz", "PO4", "PO8", "O1", "Oz", "O2")
    sample_rate_hz: float = 256.0
    decoder: str = "fbcca"
    window_s: float = 2.0
    hop_s: float = 0.125
    """Time between decoded windows [s]; 0.125 s (rather than 0.25 s) lets two agreeing windows
    confirm a selection in an eighth of a second (see :mod:`services.ssvep.decision`)."""
    n_harmonics: int = 4
    squared: bool = True
    """Filter-bank CCA combines ``w rho**2`` (Chen 2015) or, if ``False``, ``w rho``."""
    frequencies_hz: tuple[float, ...] = (6.0, 8.0, 9.0, 10.0)
    """Frequencies the decoder is calibrated for; a stimulus at another frequency cannot be selected."""
    rest_calibration_s: float = 30.0
    rest_refit_s: float = 0.0
    """Refit the rest statistics every this many seconds of windows on the last ``rest_history_s``
    (all windows, see :class:`services.ssvep.normalization.StreamingRest`); 0: keep the first fit."""
    rest_history_s: float = 240.0
    settle_s: float = 0.25
    """Filtered samples discarded after a filter reset (the filters' transient)."""
    decision: DecisionConfig = field(default_factory=DecisionConfig)
    single_stimulus_threshold_z: float | None = None
    """With one stimulus on offer, the z it must reach (``None``: the rule's own ``threshold_z``),
    and lead every calibrated frequency not on offer by the rule's margin
    (:mod:`services.ssvep.single_stimulus`). A stricter value
    (:data:`~services.ssvep.single_stimulus.STRICT_SINGLE_STIMULUS_THRESHOLD_Z`) rejects rest windows
    that the idle references let through, at the price of lone stops missed (docs/bci.md)."""
    hybrid_tails_s: tuple[float, ...] = (2.0, 1.75, 1.5, 1.25, 1.0)
    """``etrca+fbcca``, ``tdca+fbcca``: the template decoder scores the newest this many seconds of each window (each a
    part of the combined z-score, with filter-bank CCA on the whole window); lengths above the
    window are left out. Shorter tails weigh the newest EEG, where a fresh gaze's SSVEP is."""
    model_path: str = ""
    """Calibrated decoders only: the model file of ``surrogate ssvep calibrate``; its window length replaces ``window_s``."""

    def __post_init__(self) -> None:
        if self.decoder not in ONLINE_DECODERS:
            raise ValueError(f"unknown online decoder {self.decoder!r}; choose one of {list(ONLINE_DECODERS)}")
        if self.hop_s <= 0 or self.window_s <= 0:
            raise ValueError(f"window_s and hop_s must be positive, got {self.window_s}, {self.hop_s}")
        if self.rest_refit_s < 0 or (self.rest_refit_s and self.rest_history_s < self.rest_calibration_s):
            raise ValueError(
                f"rest_refit_s must be >= 0 and rest_history_s >= rest_calibration_s, got {self.rest_refit_s}, "
                f"{self.rest_history_s}"
            )
