"""A :class:`~services.motion.demonstrations.demonstration.Demonstration` from a Motive take and
its gaze fixations.

- Rigid bodies: the right wrist, the head and the torso (names given by the caller).
- Actor frame: Motive's axes mapped by :class:`MotiveAxes`; origin at the torso body's position in
  the *neutral frame* (default: the first frame). Orientations are relative to the neutral frame:
  the torso's ``R_map · R_t(t) · R_t(0)⁻¹ · R_mapᵀ`` (how it has turned since, in actor axes), the
  head's ``C · H(t) · H(0)⁻¹ · Cᵀ`` with ``H = R_tᵀ R_h`` (head in torso) and ``C = R_map · R_t(0)``
  (how the head has turned in the torso since, in the torso's axes at the neutral frame, which are
  the actor's), so a take whose neutral frame has the actor upright and looking ahead gives the
  neck's angles. Rigid-body local axes need not match anatomy.
- Occlusions: gaps up to ``max_gap_s`` are filled (positions linearly, quaternions by normalised
  linear interpolation); a longer gap is an error naming the body and the time.
- Fixations: a CSV with a header ``start_s,end_s,target`` (take time [s]; target one of
  object, face, hand, final), e.g. fixations from Pupil Labs labelled by area of interest.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from services.motion import quaternions as Q
from services.motion.actions import Action
from services.motion.demonstrations.demonstration import Demonstration
from services.motion.demonstrations.motive_csv import MotiveAxes, MotiveCsvError, MotiveTake, RigidBodyTrack
from services.motion.gaze_chain import GAZE_TARGETS, Fixation


def read_fixations_csv(path: str | Path) -> list[Fixation]:
    """Fixations from a ``start_s,end_s,target`` CSV (take time [s]); clear errors for bad rows."""
    path = Path(path)
    with path.open(newline="", encoding="utf-8-sig") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames is None or not {"start_s", "end_s", "target"} <= set(reader.fieldnames):
            raise MotiveCsvError(f"{path.name}: expected the header start_s,end_s,target, got {reader.fieldnames}")
        out = []
        for i, row in enumerate(reader):
            target = row["target"].strip().lower()
            if target not in GAZE_TARGETS:
                raise MotiveCsvError(
                    f"{path.name} row {i + 1}: target {row['target']!r} is not one of {list(GAZE_TARGETS)}"
                )
            try:
                out.append(Fixation(target, float(row["start_s"]), float(row["end_s"])))  # type: ignore[arg-type]
            except ValueError as exc:
                raise MotiveCsvError(f"{path.name} row {i + 1}: {exc}") from exc
    return out


def _fill_gaps(values: np.ndarray, name: str, rate_hz: float, max_gap_s: float, quaternion: bool) -> np.ndarray:
    out = values.copy()
    bad = ~np.all(np.isfinite(out), axis=1)
    if not bad.any():
        return out
    if bad[0] or bad[-1]:
        raise MotiveCsvError(f"{name} is not tracked at the {'start' if bad[0] else 'end'} of the selected span")
    edges = np.flatnonzero(np.diff(bad.astype(int)))
    for start, stop in zip(edges[::2] + 1, edges[1::2] + 1, strict=True):
        if (stop - start) / rate_hz > max_gap_s:
            raise MotiveCsvError(
                f"{name} is untracked for {(stop - start) / rate_hz:.3f} s from {start / rate_hz:.3f} s, "
                f"longer than max_gap_s={max_gap_s} s"
            )
        a, b = out[start - 1], out[stop]
        if quaternion and a @ b < 0:
            b = -b
        w = (np.arange(1, stop - start + 1) / (stop - start + 1))[:, None]
        out[start:stop] = (1 - w) * a + w * b
    if quaternion:
        out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out


def demonstration_from_motive(
    take: MotiveTake,
    action: Action,
    wrist_body: str,
    head_body: str,
    torso_body: str,
    fixations: list[Fixation],
    start_s: float | None = None,
    end_s: float | None = None,
    axes: MotiveAxes | None = None,
    max_gap_s: float = 0.1,
    trial_id: str = "",
) -> Demonstration:
    """The demonstration of ``action`` in ``take`` between ``start_s`` (motion onset, default the first
    frame, also the neutral frame) and ``end_s`` (default the last) [s, take time]."""
    missing = [b for b in (wrist_body, head_body, torso_body) if b not in take.bodies]
    if missing:
        raise MotiveCsvError(f"the take has no rigid bodies {missing}; it has {sorted(take.bodies)}")
    t = take.time_s
    lo = 0 if start_s is None else int(np.searchsorted(t, start_s - 1e-9))
    hi = len(t) if end_s is None else int(np.searchsorted(t, end_s + 1e-9))
    if hi - lo < 2:
        raise MotiveCsvError(f"the span {start_s}..{end_s} s holds {hi - lo} frames of the take ({t[0]}..{t[-1]} s)")
    rate = take.frame_rate_hz
    rotation = (axes or MotiveAxes()).matrix()
    q_map = Q.from_rotation_matrix(rotation)

    def track(name: str) -> tuple[np.ndarray, np.ndarray]:
        body: RigidBodyTrack = take.bodies[name]
        p = _fill_gaps(body.position_m[lo:hi], f"rigid body {name!r}", rate, max_gap_s, quaternion=False)
        q = _fill_gaps(body.quaternion_xyzw[lo:hi], f"rigid body {name!r}", rate, max_gap_s, quaternion=True)
        return p @ rotation.T, Q.make_continuous(q)

    wrist_p, _ = track(wrist_body)
    torso_p, torso_q = track(torso_body)
    _, head_q = track(head_body)
    torso_rel = Q.multiply(torso_q, Q.conjugate(torso_q[0])[None, :])  # turned since the neutral frame (Motive axes)
    torso_actor = Q.multiply(Q.multiply(q_map[None, :], torso_rel), Q.conjugate(q_map)[None, :])
    head_in_torso = Q.multiply(Q.conjugate(torso_q), head_q)  # in the torso body's axes
    head_turn = Q.multiply(head_in_torso, Q.conjugate(head_in_torso[0])[None, :])  # since the neutral frame
    to_actor = Q.multiply(q_map, torso_q[0])  # torso body axes -> actor axes at the neutral frame
    head_rel = Q.multiply(Q.multiply(to_actor[None, :], head_turn), Q.conjugate(to_actor)[None, :])
    t0 = t[lo]
    shifted = [
        Fixation(f.target, max(0.0, f.start_s - t0), min(f.end_s, t[hi - 1]) - t0)
        for f in fixations
        if f.end_s > t0 and f.start_s < t[hi - 1]
    ]
    return Demonstration(
        action=action,
        sample_rate_hz=rate,
        wrist_m=wrist_p - torso_p[0],
        head_xyzw=head_rel,
        torso_xyzw=torso_actor,
        fixations=tuple(shifted),
        trial_id=trial_id or f"{take.metadata.get('Take Name', 'take')}-{action.key}",
        source="motive",
    )
