"""Where everything stands in the world frame (x forward from the robot's start, y left, z up).

Pure data (no MuJoCo). The world is at the iCub's scale (the robot is 1.04 m tall, its arm reaches
about 0.35 m from the shoulder), so tables are low and the placing spots of seed 000 lie within
the robot's reach. Positions in [m], headings (yaw about +z) in [rad].

Scenes of the two papers share the room:

- seed 001 (drink / raise-arm): the ``desk`` with the ``can``, the seated ``user`` wearing the HMD
  (ArUco marker on its front), the ``second_table`` where a can may be dropped;
- seed 000 (placing / giving): the ``round_table`` with partners S1 (robot's left), S2 (centre),
  S3 (right) seated around it and placing spots P1, P2, P3 (left, centre, right) in front of the
  robot standing at ``ACTOR_STANCE``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Stance:
    """A planar pose: ``x``, ``y`` [m] and heading ``yaw`` [rad] (0 faces world +x)."""

    x: float
    y: float
    yaw: float


ROOM_X = (-2.5, 4.5)
ROOM_Y = (-3.0, 3.0)
WALL_HEIGHT = 2.5

ROBOT_START = Stance(0.0, 0.0, 0.0)
"""Where the robot starts by default."""

# --- seed 001: desk with the can, seated user, second table ---------------------------------
DESK_CENTRE = (1.15, 0.0)
DESK_SIZE = (0.6, 1.0)  # x, y extents
DESK_TOP_Z = 0.55
CAN_RADIUS = 0.033
CAN_HEIGHT = 0.122
CAN_MASS_KG = 0.25
CAN_XY = (0.95, -0.12)
"""The can stands on the desk, 10 cm from its near edge."""
DESK_STANCE = Stance(0.70, 0.0, 0.0)
"""Where the robot stands to take the can with its right hand."""
DRINK_START = Stance(DESK_STANCE.x - 0.05, 0.0, 0.0)
"""Where the drink experiment starts: 5 cm behind the desk stance. The camera must see the can
before it is offered: from the desk stance the can is 70° below the level (neck and eyes at their
limits look down 75°), seen nearly from above, and the can detector (trained on views up to 55°
above the can's equator) misses it in rendered views; from here it is about 60° down and detected.
The right arm still reaches the can (position IK of the palm: the arm alone straight and at
+20° of heading; arm and torso at −20° from 3 cm further back)."""

USER_SEAT = Stance(2.3, 1.9, -np.pi / 2)
"""The chair of the seated user; the user faces along ``yaw`` (towards the room centre)."""
SEAT_HEIGHT = 0.45
ARMREST_HEIGHT = 0.62

SECOND_TABLE_CENTRE = (-1.2, -2.1)
SECOND_TABLE_SIZE = (0.8, 0.6)
SECOND_TABLE_TOP_Z = 0.55

# --- seed 000: round table, partners S1-S3, placing spots P1-P3 ------------------------------
ROUND_TABLE_CENTRE = (3.35, -1.3)
ROUND_TABLE_RADIUS = 0.45
ROUND_TABLE_TOP_Z = 0.55
ACTOR_TABLE_GAP = 0.10
"""The robot's base frame stands this far behind the round table's edge [m] (0.17 until the reach
study of docs/motion.md: nearer, every placing spot is within the arm's reach with a human's torso)."""
ACTOR_STANCE = Stance(ROUND_TABLE_CENTRE[0] - ROUND_TABLE_RADIUS - ACTOR_TABLE_GAP, ROUND_TABLE_CENTRE[1], 0.0)
"""The robot (the actor) stands at the table's edge facing its centre."""
PARTNER_BEARINGS_RAD = {"S1": np.deg2rad(75.0), "S2": 0.0, "S3": np.deg2rad(-75.0)}
"""Bearing of each partner's seat from the table centre, relative to the actor's heading
(positive: to the actor's left)."""
PARTNER_DISTANCE = 0.85
"""Seat distance from the table centre [m]."""
PLACING_BEARINGS_RAD = {"P1": np.deg2rad(30.0), "P2": 0.0, "P3": np.deg2rad(-30.0)}
"""Bearing of each placing spot from the actor's chest (left, centre, right); ±35° until the reach study."""
PLACING_REACH = 0.23
"""Distance of the placing spots from the robot base, horizontally [m] (0.33 until the reach study:
P1 and P2 were 10 and 3 cm beyond the arm with the torso a human would use)."""


def partner_seat(name: str) -> Stance:
    """Seat of partner ``S1``/``S2``/``S3``, facing the table centre."""
    if name not in PARTNER_BEARINGS_RAD:
        raise KeyError(f"no partner {name!r}; choose one of {list(PARTNER_BEARINGS_RAD)}")
    bearing = ACTOR_STANCE.yaw + PARTNER_BEARINGS_RAD[name]
    cx, cy = ROUND_TABLE_CENTRE
    x, y = cx + PARTNER_DISTANCE * np.cos(bearing), cy + PARTNER_DISTANCE * np.sin(bearing)
    return Stance(float(x), float(y), float(bearing + np.pi))


def placing_spot(name: str) -> tuple[float, float, float]:
    """Centre of placing spot ``P1``/``P2``/``P3`` on the round table's top [m]."""
    if name not in PLACING_BEARINGS_RAD:
        raise KeyError(f"no placing spot {name!r}; choose one of {list(PLACING_BEARINGS_RAD)}")
    bearing = ACTOR_STANCE.yaw + PLACING_BEARINGS_RAD[name]
    x = ACTOR_STANCE.x + PLACING_REACH * np.cos(bearing)
    y = ACTOR_STANCE.y + PLACING_REACH * np.sin(bearing)
    return float(x), float(y), ROUND_TABLE_TOP_Z
