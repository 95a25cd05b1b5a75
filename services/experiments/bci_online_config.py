"""What an online BCI session runs and how it is scored: :class:`OnlineConfig`, and
:func:`config_from` that builds one from a command line, a mapping or another config (the session
itself: :mod:`services.experiments.bci_online`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

DEFAULT_EEG = ("surrogate", "eeg")


class OnlineConfig(BaseModel):
    """What an online session runs and how it is scored."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    scenario: str = "compose/scenarios/bci_online.yaml"
    seed: int = Field(
        default=1000,
        ge=0,
        description="seed of the simulated user and the EEG subject (typical preset); "
        "seeds >= 1000 are subjects no decoder default was tuned on (development subjects are < 100)",
    )
    seeds: str = Field(
        default="",
        pattern=r"^[0-9,\- ]*$",
        description="several subject seeds (e.g. '1000-1002'): one session each, figures pooled; overrides seed",
    )
    rtf: float = Field(
        default=1.0,
        ge=0,
        description="the most sim seconds per wall second of the lockstep clock (0: as fast as it goes)",
    )
    lockstep: bool = Field(default=True, description="run in lockstep (deterministic); off: the clock at --rtf")
    rescore: str = Field(default="", description="score this recording of a session instead of running one")
    eeg_command: tuple[str, ...] = DEFAULT_EEG
    """How to start the EEG source (a stack-file command); tests substitute a stand-in."""
    ssvep_command: tuple[str, ...] = ("surrogate", "ssvep")
    eeg_args: tuple[str, ...] = ()
    """Extra flags for ``surrogate eeg`` (e.g. ``--preset typical``)."""
    ssvep_args: tuple[str, ...] = ()
    decoder: str = Field(
        default="fbcca",
        pattern=r"^(fbcca|cca|etrca|etrca\+fbcca|tdca|tdca\+fbcca)$",
        description="ssvep decoder; the calibrated ones (etrca, tdca, etrca+fbcca, tdca+fbcca) first run "
        "`surrogate ssvep calibrate` for the same "
        "subject seed (its own session seed) and pass --decoder ... --model to the ssvep service",
    )
    user_args: tuple[str, ...] = ()
    ui_args: tuple[str, ...] = ("--view-rate-hz", "5")
    within_s: float = Field(default=2.5, gt=0)
    late_grace_s: float = Field(
        default=1.0, ge=0, description="an intent this soon after the gaze left still counts for it [s]"
    )
    warmup_s: float = Field(
        default=30.0,
        ge=0,
        description="sim seconds ignored at the start: the decoder's rest calibration (ssvep --rest-calibration-s) [s]",
    )
    log_dir: str = Field(default="", description="where each session's recording and logs go (default: a temp dir)")


def config_from(args: object) -> OnlineConfig:
    """An :class:`OnlineConfig` from an argparse namespace, a mapping, or a config.

    Reads the fields of :class:`OnlineConfig` by name; ``online_<field>`` wins over ``<field>`` (so
    a shared parser can keep, say, its offline ``--seed`` apart); other names are ignored; ``None``
    keeps the default; ``*_args`` may be one string of flags."""
    if isinstance(args, OnlineConfig):
        return args
    values: Mapping[str, Any] = args if isinstance(args, Mapping) else vars(args)
    chosen: dict[str, Any] = {}
    for name in OnlineConfig.model_fields:
        for key in (name, f"online_{name}"):
            if values.get(key) is not None:
                chosen[name] = values[key]
    for name in ("eeg_args", "ssvep_args", "user_args", "ui_args", "eeg_command", "ssvep_command"):
        if isinstance(chosen.get(name), str):
            chosen[name] = tuple(str(chosen[name]).split())
    return OnlineConfig(**chosen)
