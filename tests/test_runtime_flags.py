"""Service flags from a config model: every scalar field is a flag, optional ones included."""

from __future__ import annotations

import argparse

import pytest
from pydantic import BaseModel

from services.runtime import add_config_arguments, config_overrides
from services.ssvep.main import SsvepConfig


class _Config(BaseModel):
    rate_hz: float = 2.0
    name: str = "x"
    threshold: float | None = None
    """``None``: a default chosen elsewhere (e.g. per decoder)."""
    count: int | None = None
    verbose: bool = False


def _parse(model: type[BaseModel], argv: list[str]) -> dict[str, object]:
    parser = argparse.ArgumentParser()
    add_config_arguments(parser, model)
    return config_overrides(parser.parse_args(argv), model)


def test_optional_scalar_fields_are_flags_and_omitted_flags_keep_the_default() -> None:
    assert _parse(_Config, ["--threshold", "3.5", "--count", "2", "--verbose"]) == {
        "threshold": 3.5,
        "count": 2,
        "verbose": True,
    }
    assert _parse(_Config, []) == {}
    with pytest.raises(SystemExit):
        _parse(_Config, ["--threshold", "high"])


def test_the_ssvep_rule_flags_reach_the_decision() -> None:
    overrides = _parse(SsvepConfig, ["--threshold-z", "4", "--agreeing-windows", "2", "--rest-refit-s", "0"])
    cfg = SsvepConfig.model_validate(overrides)
    assert cfg.decision().threshold_z == 4.0 and cfg.decision().agreeing_windows == 2
    assert cfg.online().rest_refit_s == 0.0
