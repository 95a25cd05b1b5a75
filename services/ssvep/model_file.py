"""The calibrated model file written by ``surrogate ssvep calibrate`` and read by the calibrated decoders.

Two kinds, told apart by ``format``: ensemble TRCA (``"surrogate-etrca"``, for ``--decoder etrca``
and ``etrca+fbcca``) and TDCA (``"surrogate-tdca"``, for ``tdca`` and ``tdca+fbcca``). Each is a
NumPy ``.npz`` (no pickles) holding

- ``format`` (str): ``"surrogate-etrca"`` or ``"surrogate-tdca"``; ``version`` (int): 1;
- ``frequencies_hz`` (n_classes,) [Hz], ``sample_rate_hz`` () [Hz], ``window_s`` () [s];
- ``templates`` (n_bands, n_classes, n_channels, n_template) [µV, filtered]: class templates
  starting at phase zero of their own stimulus, ``n_template = window + one period of the slowest
  stimulus + 1`` samples;
- ``filters``: eTRCA, (n_bands, n_classes, n_channels), the TRCA spatial filters; TDCA,
  (n_bands, n_channels * n_delays, n_components), the discriminant filters on delay-embedded windows;
- TDCA only: ``n_delays`` (), ``n_harmonics`` () (the projection subspace);
- ``weights`` (n_bands,): sub-band weights; ``channel_names`` (n_channels,) str;
- ``phase_convention`` (str): ``"schemas.bci.stimulus_phase_rad"``: the phase of stimulus ``k`` at sim time
  ``t`` is ``2 pi f_k (t - stamp_s) + phase_rad`` (``ui/stimuli``), templates start where it is 0;
- ``subject_seed``, ``session_seed``, ``trials_per_class``, ``preset`` (provenance only).

:func:`load_model` checks all of it and raises :class:`ModelFileError` naming what is wrong.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from services.ssvep.tdca import TDCA
from services.ssvep.templates import PhaseLockedTemplates
from services.ssvep.trca import TRCA

MODEL_FORMATS: dict[str, str] = {"etrca": "surrogate-etrca", "tdca": "surrogate-tdca"}
"""Calibration method -> the ``format`` its model files carry."""
MODEL_VERSION = 1
PHASE_CONVENTION = "schemas.bci.stimulus_phase_rad"
REQUIRED = (
    "format",
    "version",
    "frequencies_hz",
    "sample_rate_hz",
    "window_s",
    "templates",
    "filters",
    "weights",
    "channel_names",
    "phase_convention",
)
TDCA_REQUIRED = ("n_delays", "n_harmonics")


class ModelFileError(ValueError):
    """A missing, unreadable, corrupt or mismatched model file."""


def model_method(model: PhaseLockedTemplates) -> str:
    """``"etrca"`` or ``"tdca"``: the calibration method a fitted model comes from."""
    if isinstance(model, TDCA):
        return "tdca"
    if isinstance(model, TRCA):
        return "etrca"
    raise TypeError(f"not a calibrated SSVEP model: {type(model).__name__}")


def save_model(path: str | Path, model: PhaseLockedTemplates, channel_names: Sequence[str], **provenance: Any) -> Path:
    """Write a fitted :class:`TRCA` (ensemble) or :class:`TDCA` to ``path`` (``.npz``); returns the path written."""
    if not hasattr(model, "templates_"):
        raise ValueError(f"the {type(model).__name__} model is not fitted")
    method = model_method(model)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = dict(
        format=np.array(MODEL_FORMATS[method]),
        version=np.array(MODEL_VERSION),
        frequencies_hz=np.asarray(model.frequencies_hz, dtype=float),
        sample_rate_hz=np.array(float(model.sample_rate_hz)),
        window_s=np.array(float(model.window_s)),
        templates=model.templates_,
        filters=model.filters_,  # type: ignore[attr-defined]
        weights=model.weights_,
        channel_names=np.array(list(channel_names)),
        phase_convention=np.array(PHASE_CONVENTION),
    )
    if isinstance(model, TDCA):
        arrays.update(n_delays=np.array(model.n_delays), n_harmonics=np.array(model.n_harmonics))
    else:
        assert isinstance(model, TRCA)
        arrays["ensemble"] = np.array(bool(model.ensemble))
    arrays.update({k: np.array(v) for k, v in provenance.items()})
    with path.open("wb") as f:
        np.savez(f, **arrays)  # type: ignore[arg-type]
    return path


def load_model(
    path: str | Path,
    frequencies_hz: Sequence[float] | None = None,
    sample_rate_hz: float | None = None,
    channel_names: Sequence[str] | None = None,
) -> tuple[PhaseLockedTemplates, dict[str, Any]]:
    """Read a model file; check it against the decoder's frequencies, sample rate and channels.

    Returns the fitted :class:`TRCA` or :class:`TDCA` and the provenance fields. Raises :class:`ModelFileError`."""
    path = Path(path)
    name = repr(str(path))
    if not path.is_file():
        raise ModelFileError(f"model file {name} does not exist; run `surrogate ssvep calibrate --out {path}` first")
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except Exception as exc:  # zip/npy errors of several kinds
        raise ModelFileError(f"model file {name} is not a readable .npz: {exc}") from exc
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise ModelFileError(f"model file {name} lacks {missing}")
    kind = str(data["format"])
    method = {f: m for m, f in MODEL_FORMATS.items()}.get(kind)
    if method is None or int(data["version"]) != MODEL_VERSION:
        raise ModelFileError(
            f"{name} is format {kind!r} v{int(data['version'])}, expected one of "
            f"{sorted(MODEL_FORMATS.values())} v{MODEL_VERSION}"
        )
    if str(data["phase_convention"]) != PHASE_CONVENTION:
        raise ModelFileError(
            f"{name} uses phase convention {str(data['phase_convention'])!r}, expected {PHASE_CONVENTION!r}"
        )
    if method == "tdca":
        missing = [k for k in TDCA_REQUIRED if k not in data]
        if missing:
            raise ModelFileError(f"TDCA model file {name} lacks {missing}")
    freqs = tuple(float(f) for f in data["frequencies_hz"])
    fs = float(data["sample_rate_hz"])
    names = tuple(str(n) for n in data["channel_names"])
    templates, filters, weights = data["templates"], data["filters"], data["weights"]
    n_bands, n_classes = weights.shape[0], len(freqs)
    model: PhaseLockedTemplates
    if method == "tdca":
        n_delays = int(data["n_delays"])
        model = TDCA(
            freqs,
            float(data["window_s"]),
            fs,
            n_bands=n_bands,
            n_delays=n_delays,
            n_components=filters.shape[-1] if filters.ndim == 3 else 1,
            n_harmonics=int(data["n_harmonics"]),
        )
        filters_ok = filters.ndim == 3 and filters.shape[:2] == (n_bands, len(names) * n_delays)
    else:
        model = TRCA(freqs, float(data["window_s"]), fs, ensemble=bool(data.get("ensemble", True)), n_bands=n_bands)
        filters_ok = filters.shape == (n_bands, n_classes, len(names))
    if templates.ndim != 4 or templates.shape[:3] != (n_bands, n_classes, len(names)) or not filters_ok:
        raise ModelFileError(
            f"{name}: inconsistent shapes templates {templates.shape}, filters {filters.shape}, "
            f"{n_bands} bands, {n_classes} classes, {len(names)} channels"
        )
    if not (np.all(np.isfinite(templates)) and np.all(np.isfinite(filters)) and np.all(np.isfinite(weights))):
        raise ModelFileError(f"{name}: templates or filters hold NaN or infinite values")
    if frequencies_hz is not None and not np.allclose(freqs, tuple(frequencies_hz)):
        raise ModelFileError(
            f"{name} was calibrated for {list(freqs)} Hz, the decoder expects {list(frequencies_hz)} Hz"
        )
    if sample_rate_hz is not None and abs(fs - sample_rate_hz) > 1e-6:
        raise ModelFileError(f"{name} was calibrated at {fs} Hz, the decoder expects {sample_rate_hz} Hz")
    if channel_names is not None and names != tuple(channel_names):
        raise ModelFileError(
            f"{name} was calibrated on channels {list(names)}, the decoder expects {list(channel_names)}"
        )
    if templates.shape[3] != model.template_samples():
        raise ModelFileError(f"{name}: templates of {templates.shape[3]} samples, expected {model.template_samples()}")
    model.templates_, model.weights_ = templates, weights
    model.filters_ = filters  # type: ignore[attr-defined]
    model.classes_ = np.arange(n_classes)
    provenance = {k: data[k].item() for k in data if k not in REQUIRED and k not in ("ensemble", *TDCA_REQUIRED)}
    return model, provenance
