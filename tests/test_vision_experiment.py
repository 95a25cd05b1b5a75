"""The vision experiment's pure parts: the scripted base path, the verdict, the CLI's options."""

from __future__ import annotations

import math

import pytest

from services.experiments.base_path import command_at, segments_for, total_duration_s, walked_m
from services.experiments.base_path_driver import parse_moves
from services.experiments.main import build_parser
from services.experiments.vision import verdict
from services.experiments.vision_closed_loop import MOVES


def test_path_walks_what_it_says_and_stops() -> None:
    segments = segments_for([("hold", 2.0), ("walk", 1.0), ("turn", -math.pi / 2)], 0.1, 0.15, settle_s=0.5)
    assert walked_m(segments) == pytest.approx(1.0)
    assert total_duration_s(segments) == pytest.approx(2.0 + 10.0 + 0.5 + math.pi / 2 / 0.15 + 0.5)
    assert command_at(segments, 1.0) == (0.0, 0.0)
    assert command_at(segments, 3.0) == (0.1, 0.0)
    assert command_at(segments, 12.2) == (0.0, 0.0)  # settling after the walk
    assert command_at(segments, 13.0) == (0.0, -0.15)
    assert command_at(segments, 100.0) == (0.0, 0.0)
    assert command_at(segments, -1.0) == (0.0, 0.0)


def test_the_experiment_path_is_3_m_within_the_paper_limits() -> None:
    segments = segments_for(MOVES, 0.1, 0.15)
    assert walked_m(segments) == pytest.approx(3.0)
    assert all(0 <= s.linear_mps <= 0.1 and abs(s.angular_radps) <= 0.15 for s in segments)


def test_bad_moves_are_named() -> None:
    with pytest.raises(ValueError, match="unknown move 'jump'"):
        segments_for([("jump", 1.0)], 0.1, 0.15)
    with pytest.raises(ValueError, match="expected 'KIND AMOUNT'"):
        parse_moves("walk")
    assert parse_moves("hold 3, turn -1.5708") == [("hold", 3.0), ("turn", -1.5708)]


def test_verdict_names_each_missed_target_and_each_missing_part() -> None:
    good = {
        "marker": {"median_mm": 0.4, "p95_mm": 1.0, "median_deg": 0.3, "p95_deg": 0.7},
        "slam": {"drift_pct": 0.5},
        "memory": {"error_mm": 10.0},
        "can": {"median_mm": 1.1, "p95_mm": 1.6, "recall": 0.98},
        "forearm": {"median_mm": 1.3, "p95_mm": 2.6},
        "false_detections": 0,
    }
    assert verdict(good) == []
    bad = dict(good, slam={"drift_pct": 2.5}, memory={"available": False, "reason": "never memorised"})
    bad["false_detections"] = 2
    bad["can"] = {"median_mm": 1.1, "p95_mm": 12.0, "recall": 0.9}
    bad["forearm"] = {"available": False, "reason": "skipped (--forearm-views 0)"}
    failures = verdict(bad)
    assert "can.p95_mm = 12.0 exceeds 10.0" in failures
    assert "can.recall = 0.9 below 0.95" in failures
    assert "forearm.median_mm missing (skipped (--forearm-views 0))" in failures
    assert "slam.drift_pct = 2.5 exceeds 1.0" in failures
    assert "memory.error_mm missing (never memorised)" in failures
    assert "false_detections = 2 (expected 0)" in failures


def test_experiment_vision_parser_takes_its_options_and_refuses_a_misspelt_one() -> None:
    args = build_parser().parse_args(
        ["vision", "--marker-views", "5", "--no-closed-loop", "--json", "x.json", "--can-views", "7"]
    )
    assert args.marker_views == 5 and args.no_closed_loop and args.json == "x.json" and args.can_views == 7
    assert tuple(args.can_distance) == (0.6, 1.2) and args.forearm_views == 80
    assert args.speed_mps == 0.1 and args.turn_radps == 0.15
    with pytest.raises(SystemExit):
        build_parser().parse_args(["vision", "--marker-veiws", "5"])
