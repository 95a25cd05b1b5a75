"""Importer of OptiTrack Motive CSV exports (rigid bodies: positions and quaternions per frame).

Motive's CSV export (format versions 1.2x, "Header information" on, Rotation Type *Quaternion*),
as documented by OptiTrack (docs.optitrack.com, *Data Export: CSV*) and read by e.g. pathviewr's
``read_motive_csv``:

1. one line of metadata as key,value pairs: ``Format Version,1.23,Take Name,...,Capture Frame
   Rate,120.000000,Export Frame Rate,120.000000,...,Rotation Type,Quaternion,Length
   Units,Meters,Coordinate Space,Global``;
2. an empty line;
3. label rows whose second cell names them: ``,Type,Rigid Body,Rigid Body,...`` (also ``Rigid
   Body Marker``, ``Marker``), ``,Name,Head,Head,...``, ``,ID,1,1,...`` (newer exports add
   ``,Parent,...``);
4. a row of quantities, ``,,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean
   Marker Error``, and a row of axes, ``Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,``;
5. one row per frame; an occluded body leaves its cells empty.

Only rigid bodies' Rotation (X, Y, Z, W) and Position (X, Y, Z) are read; markers and quality
columns are skipped. Positions are converted to metres from ``Length Units``. Axes stay Motive's
(by default y up); :class:`MotiveAxes` maps them to Surrogate's (x forward, y left, z up).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

LENGTH_UNITS_M = {"Meters": 1.0, "Centimeters": 0.01, "Millimeters": 0.001}
_AXES = {"x": 0, "y": 1, "z": 2}


class MotiveCsvError(ValueError):
    """A file that is not a Motive rigid-body CSV export of the expected kind."""


@dataclass(frozen=True)
class RigidBodyTrack:
    """One rigid body over the take, in Motive's axes: ``position_m`` (n, 3) [m] and
    ``quaternion_xyzw`` (n, 4); NaN rows where the body was not tracked."""

    position_m: np.ndarray
    quaternion_xyzw: np.ndarray


@dataclass(frozen=True)
class MotiveTake:
    """A parsed export: ``metadata`` (header key → value), ``frame`` (n,), ``time_s`` (n,) [s],
    ``bodies`` (name → :class:`RigidBodyTrack`), ``frame_rate_hz`` (the export frame rate)."""

    metadata: dict[str, str]
    frame: np.ndarray
    time_s: np.ndarray
    bodies: dict[str, RigidBodyTrack] = field(default_factory=dict)

    @property
    def frame_rate_hz(self) -> float:
        return float(self.metadata.get("Export Frame Rate") or self.metadata["Capture Frame Rate"])


@dataclass(frozen=True)
class MotiveAxes:
    """Which signed Motive axis is Surrogate's forward, left and up (default: Motive's y up, the
    actor facing +z, +x to the actor's left). Must form a right-handed frame."""

    forward: str = "+z"
    left: str = "+x"
    up: str = "+y"

    def matrix(self) -> np.ndarray:
        """(3, 3) rotation taking Motive coordinates to Surrogate's (rows: forward, left, up)."""
        rows = []
        for name, spec in (("forward", self.forward), ("left", self.left), ("up", self.up)):
            if len(spec) != 2 or spec[0] not in "+-" or spec[1] not in _AXES:
                raise MotiveCsvError(f"axis {name}={spec!r}: expected a sign and an axis, e.g. '+z' or '-x'")
            row = np.zeros(3)
            row[_AXES[spec[1]]] = 1.0 if spec[0] == "+" else -1.0
            rows.append(row)
        out = np.array(rows)
        if not np.isclose(np.linalg.det(out), 1.0):
            raise MotiveCsvError(
                f"axes forward={self.forward}, left={self.left}, up={self.up} do not form a right-handed frame"
            )
        return out


def _metadata(row: list[str]) -> dict[str, str]:
    cells = [c.strip() for c in row]
    return {cells[i]: cells[i + 1] for i in range(0, len(cells) - 1, 2) if cells[i]}


def read_motive_csv(path: str | Path) -> MotiveTake:
    """Parse a Motive CSV export; raises :class:`MotiveCsvError` naming what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise MotiveCsvError(f"Motive CSV {str(path)!r} does not exist")
    with path.open(newline="", encoding="utf-8-sig") as f:
        rows = list(csv.reader(f))
    if not rows or not rows[0] or rows[0][0].strip() != "Format Version":
        raise MotiveCsvError(
            f"{path.name}: the first line must be Motive's header ('Format Version,...'); "
            "export with 'Header information' enabled"
        )
    metadata = _metadata(rows[0])
    if metadata.get("Rotation Type", "Quaternion") != "Quaternion":
        raise MotiveCsvError(
            f"{path.name}: Rotation Type is {metadata['Rotation Type']!r}; export with Rotation Type = Quaternion"
        )
    units = metadata.get("Length Units", "Meters")
    if units not in LENGTH_UNITS_M:
        raise MotiveCsvError(f"{path.name}: Length Units {units!r} is not one of {sorted(LENGTH_UNITS_M)}")
    axis_row = next((i for i, r in enumerate(rows) if r[:2] == ["Frame", "Time (Seconds)"]), None)
    if axis_row is None or axis_row < 2:
        raise MotiveCsvError(f"{path.name}: no 'Frame,Time (Seconds),...' row of axes")
    labels = {r[1].strip(): r for r in rows[1:axis_row] if len(r) > 1 and r[1].strip() in ("Type", "Name", "ID")}
    if "Type" not in labels or "Name" not in labels:
        raise MotiveCsvError(f"{path.name}: the Type and Name rows above the data are missing")
    kinds, axes = rows[axis_row - 1], rows[axis_row]
    width = len(axes)
    cells = {k: (v + [""] * width)[:width] for k, v in labels.items()}
    kinds = (kinds + [""] * width)[:width]
    columns: dict[str, dict[str, int]] = {}
    for j in range(2, width):
        if cells["Type"][j].strip() != "Rigid Body" or kinds[j].strip() not in ("Rotation", "Position"):
            continue
        key = ("q" if kinds[j].strip() == "Rotation" else "p") + axes[j].strip().lower()
        columns.setdefault(cells["Name"][j].strip(), {})[key] = j
    if not columns:
        raise MotiveCsvError(f"{path.name}: no rigid body with Rotation and Position columns")
    data = rows[axis_row + 1 :]
    data = [r for r in data if any(c.strip() for c in r)]
    if not data:
        raise MotiveCsvError(f"{path.name}: no frames after the header")
    short = [i for i, r in enumerate(data) if len(r) < 2]
    if short:
        raise MotiveCsvError(f"{path.name}: frame row {short[0]} is truncated")
    table = np.full((len(data), width), np.nan)
    for i, r in enumerate(data):
        for j, c in enumerate(r[:width]):
            c = c.strip()
            if c:
                try:
                    table[i, j] = float(c)
                except ValueError as exc:
                    raise MotiveCsvError(f"{path.name}: frame row {i}, column {j}: {c!r} is not a number") from exc
    scale = LENGTH_UNITS_M[units]
    bodies = {}
    for name, cols in columns.items():
        missing = [k for k in ("qx", "qy", "qz", "qw", "px", "py", "pz") if k not in cols]
        if missing:
            raise MotiveCsvError(f"{path.name}: rigid body {name!r} lacks the columns {missing}")
        bodies[name] = RigidBodyTrack(
            position_m=table[:, [cols["px"], cols["py"], cols["pz"]]] * scale,
            quaternion_xyzw=table[:, [cols["qx"], cols["qy"], cols["qz"], cols["qw"]]],
        )
    return MotiveTake(metadata, table[:, 0], table[:, 1], bodies)
