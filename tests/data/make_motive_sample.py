"""Writes ``motive_sample.csv`` and ``motive_sample_fixations.csv``: a 0.5 s take at 60 Hz in Motive's
CSV export layout (format 1.23, millimetres, quaternions, y up) with known motion, for
``tests/test_motion_motive.py``. Run from the repository root: ``python tests/data/make_motive_sample.py``.

Known motion (actor frame = Motive's +z forward, +x left, +y up): the torso turns left about the
vertical by 20°·s, the head turns left in the torso by 30°·s, s = t / 0.5 s; the wrist moves from
(0.30, -0.20, -0.30) m to (0.45, 0.10, -0.25) m relative to the torso body's start. The torso
body's local axes are turned 90° about x against the actor's (its axes need not be anatomical).
The head is occluded at frames 10-11; a marker column and a Mean Marker Error column are there to
be skipped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

HERE = Path(__file__).resolve().parent
RATE, N = 60.0, 31
TORSO_START_MOTIVE_MM = np.array([100.0, 1250.0, -400.0])


def actor_to_motive(v: np.ndarray) -> np.ndarray:
    """(forward, left, up) → Motive (x, y, z) with forward = +z, left = +x, up = +y."""
    return np.array([v[1], v[2], v[0]])


def main() -> None:
    t = np.arange(N) / RATE
    s = t / t[-1]
    offset = Rotation.from_euler("x", 90, degrees=True)  # torso body axes vs anatomy
    rows = []
    for i in range(N):
        torso_turn = Rotation.from_rotvec(np.deg2rad(20.0 * s[i]) * np.array([0.0, 1.0, 0.0]))  # about Motive up
        torso = torso_turn * offset
        head_turn_actor = Rotation.from_rotvec(np.deg2rad(30.0 * s[i]) * np.array([0.0, 1.0, 0.0]))
        head = torso_turn * head_turn_actor * offset  # the same rigid-body axes convention as the torso
        wrist_actor = np.array([0.30, -0.20, -0.30]) + s[i] * np.array([0.15, 0.30, 0.05])
        wrist = TORSO_START_MOTIVE_MM + 1000.0 * actor_to_motive(wrist_actor)
        cells = [str(i), f"{t[i]:.6f}"]
        for q, p in (
            (head.as_quat(), TORSO_START_MOTIVE_MM + np.array([0.0, 300.0, 0.0])),
            (torso.as_quat(), TORSO_START_MOTIVE_MM),
        ):
            cells += [f"{v:.6f}" for v in q] + [f"{v:.4f}" for v in p] + ["0.000210"]
        if i in (10, 11):
            cells[2:10] = [""] * 8  # head occluded
        cells += ["0.000000", "0.000000", "0.000000", "1.000000"] + [f"{v:.4f}" for v in wrist]
        cells += [f"{v:.4f}" for v in wrist + 20.0]  # a marker, skipped
        rows.append(",".join(cells))
    rigid = ["Rigid Body"] * 8
    header = [
        "Format Version,1.23,Take Name,sample_give_left,Capture Frame Rate,120.000000,Export Frame Rate,60.000000,"
        "Capture Start Time,2018-03-01 10.00.00.000 AM,Total Frames in Take,61,Total Exported Frames,31,"
        "Rotation Type,Quaternion,Length Units,Millimeters,Coordinate Space,Global",
        "",
        ",Type," + ",".join(rigid + rigid + ["Rigid Body"] * 7 + ["Marker"] * 3),
        ",Name," + ",".join(["Head"] * 8 + ["Torso"] * 8 + ["RightWrist"] * 7 + ["RightWrist:Marker1"] * 3),
        ",ID," + ",".join(["1"] * 8 + ["2"] * 8 + ["3"] * 7 + ["4"] * 3),
        ",,"
        + ",".join(
            (["Rotation"] * 4 + ["Position"] * 3 + ["Mean Marker Error"]) * 2
            + ["Rotation"] * 4
            + ["Position"] * 3
            + ["Position"] * 3
        ),
        "Frame,Time (Seconds),"
        + ",".join(
            (["X", "Y", "Z", "W", "X", "Y", "Z", ""]) * 2 + ["X", "Y", "Z", "W", "X", "Y", "Z"] + ["X", "Y", "Z"]
        ),
    ]
    (HERE / "motive_sample.csv").write_text("\n".join(header + rows) + "\n")
    (HERE / "motive_sample_fixations.csv").write_text(
        "start_s,end_s,target\n0.0,0.15,object\n0.18,0.34,face\n0.36,0.5,hand\n"
    )


if __name__ == "__main__":
    main()
