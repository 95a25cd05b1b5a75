"""The Motive CSV importer on a small file in Motive's export layout with known motion
(``tests/data/make_motive_sample.py`` writes it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from services.motion import quaternions as Q
from services.motion.actions import Action
from services.motion.demonstrations.motive_csv import MotiveAxes, MotiveCsvError, read_motive_csv
from services.motion.demonstrations.motive_import import demonstration_from_motive, read_fixations_csv

DATA = Path(__file__).resolve().parent / "data"
SAMPLE = DATA / "motive_sample.csv"


def _demo(**kwargs: object):
    take = read_motive_csv(SAMPLE)
    fixations = read_fixations_csv(DATA / "motive_sample_fixations.csv")
    return demonstration_from_motive(take, Action("give", "left"), "RightWrist", "Head", "Torso", fixations, **kwargs)  # type: ignore[arg-type]


def test_reads_rigid_bodies_in_metres_and_skips_markers() -> None:
    take = read_motive_csv(SAMPLE)
    assert sorted(take.bodies) == ["Head", "RightWrist", "Torso"]
    assert take.frame_rate_hz == 60.0 and take.metadata["Format Version"] == "1.23"
    np.testing.assert_allclose(take.bodies["Torso"].position_m[0], [0.1, 1.25, -0.4])
    assert np.isnan(take.bodies["Head"].quaternion_xyzw[10]).all()  # occluded cells stay empty


def test_known_motion_comes_out_in_the_actor_frame() -> None:
    demo = _demo()
    s = demo.time_s / demo.time_s[-1]
    np.testing.assert_allclose(Q.to_euler_ypr(demo.torso_xyzw)[:, 0], np.deg2rad(20.0) * s, atol=1e-5)
    head = Q.to_euler_ypr(demo.head_xyzw)
    np.testing.assert_allclose(head[:, 0], np.deg2rad(30.0) * s, atol=1e-4)  # the occluded frames are filled
    np.testing.assert_allclose(head[:, 1:], 0.0, atol=1e-4)
    expected = np.array([0.30, -0.20, -0.30])[None, :] + s[:, None] * np.array([0.15, 0.30, 0.05])
    np.testing.assert_allclose(demo.wrist_m, expected, atol=1e-6)
    assert [f.target for f in demo.fixations] == ["object", "face", "hand"]
    assert demo.source == "motive"


def test_a_span_shifts_time_and_fixations_to_motion_onset() -> None:
    demo = _demo(start_s=0.2, end_s=0.45)
    assert demo.time_s[0] == 0.0 and demo.duration_s == pytest.approx(0.25, abs=1 / 60)
    assert demo.fixations[0].target == "face" and demo.fixations[0].start_s == 0.0


def test_bad_files_and_settings_are_named(tmp_path: Path) -> None:
    text = SAMPLE.read_text()
    euler = tmp_path / "euler.csv"
    euler.write_text(text.replace("Rotation Type,Quaternion", "Rotation Type,XYZ"))
    with pytest.raises(MotiveCsvError, match="export with Rotation Type = Quaternion"):
        read_motive_csv(euler)
    plain = tmp_path / "plain.csv"
    plain.write_text("\n".join(text.splitlines()[6:]))
    with pytest.raises(MotiveCsvError, match="'Header information' enabled"):
        read_motive_csv(plain)
    with pytest.raises(MotiveCsvError, match="no rigid bodies \\['Chest'\\]"):
        demonstration_from_motive(read_motive_csv(SAMPLE), Action("give", "left"), "RightWrist", "Head", "Chest", [])
    with pytest.raises(MotiveCsvError, match=r"longer than max_gap_s=0\.01 s"):
        _demo(max_gap_s=0.01)
    with pytest.raises(MotiveCsvError, match="right-handed"):
        MotiveAxes(forward="+z", left="+x", up="-y").matrix()
    bad_fix = tmp_path / "fix.csv"
    bad_fix.write_text("start_s,end_s,target\n0.0,0.2,elbow\n")
    with pytest.raises(MotiveCsvError, match="'elbow' is not one of"):
        read_fixations_csv(bad_fix)
