"""Demonstrations stored as MCAP in the project's schemas, so they open in Foxglove.

Channels (keys from :mod:`schemas.registry`): ``<ns>/motion/demo/trial`` (one
:class:`~schemas.motion.DemonstrationTrial` per trial), ``<ns>/motion/demo/pose`` (one
:class:`~schemas.motion.HumanPose` per frame), ``<ns>/motion/demo/fixation`` (one
:class:`~schemas.motion.GazeFixation` per fixation); JSON messages with their JSON Schemas,
as the recorder writes them. Trials follow each other on one time line, ``TRIAL_GAP_S`` apart;
log time = publish time = that time line [ns].
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from schemas.base import Header, Message, Quaternion, Vector3
from schemas.motion import DemonstrationTrial, GazeFixation, HumanPose
from schemas.registry import DEFAULT_NAMESPACE, topic_of_model
from services.motion.actions import Action
from services.motion.demonstrations.demonstration import Demonstration
from services.motion.gaze_chain import Fixation
from services.recorder.channels import MESSAGE_ENCODING, SCHEMA_ENCODING, json_schema_bytes

TRIAL_GAP_S = 1.0
FRAME = "actor"
MODELS: dict[str, type[Message]] = {"trial": DemonstrationTrial, "pose": HumanPose, "fixation": GazeFixation}


class DemonstrationFileError(ValueError):
    """An MCAP file that holds no demonstrations or inconsistent ones."""


def _ns(seconds: float) -> int:
    return round(seconds * 1e9)


def write_demonstrations(path: str | Path, demonstrations: Sequence[Demonstration], namespace: str = DEFAULT_NAMESPACE):
    """Write ``demonstrations`` to an MCAP file at ``path``; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="", library="surrogate-motion-demonstrations")
        channel = {}
        for kind, model in MODELS.items():
            schema_id = writer.register_schema(model.schema_name, SCHEMA_ENCODING, json_schema_bytes(model))
            channel[kind] = writer.register_channel(topic_of_model(model).key(namespace), MESSAGE_ENCODING, schema_id)
        seq = dict.fromkeys(MODELS, 0)

        def put(kind: str, stamp_ns: int, message: DemonstrationTrial | HumanPose | GazeFixation) -> None:
            writer.add_message(channel[kind], stamp_ns, message.model_dump_json().encode(), stamp_ns, seq[kind])
            seq[kind] += 1

        onset_s = 0.0
        for d in demonstrations:
            onset = _ns(onset_s)
            goal = (
                Vector3(**dict(zip("xyz", map(float, d.goal_m), strict=True)))
                if np.all(np.isfinite(d.goal_m))
                else None
            )
            put(
                "trial",
                onset,
                DemonstrationTrial(
                    header=Header(stamp_ns=onset, frame_id=FRAME, seq=seq["trial"]),
                    trial_id=d.trial_id,
                    action=d.action.kind,
                    side=d.action.side,
                    source=d.source,
                    sample_rate_hz=d.sample_rate_hz,
                    duration_s=d.duration_s,
                    goal=goal,
                    seat_bearing_rad=float(d.seat_bearing_rad) if np.isfinite(d.seat_bearing_rad) else None,
                ),
            )
            for f in d.fixations:
                stamp = onset + _ns(f.start_s)
                header = Header(stamp_ns=stamp, frame_id=FRAME, seq=seq["fixation"])
                put(
                    "fixation",
                    stamp,
                    GazeFixation(header=header, trial_id=d.trial_id, target=f.target, duration_s=f.duration_s),
                )
            for i, t in enumerate(d.time_s):
                stamp = onset + _ns(float(t))
                put(
                    "pose",
                    stamp,
                    HumanPose(
                        header=Header(stamp_ns=stamp, frame_id=FRAME, seq=seq["pose"]),
                        trial_id=d.trial_id,
                        wrist=Vector3(x=d.wrist_m[i, 0], y=d.wrist_m[i, 1], z=d.wrist_m[i, 2]),
                        head=Quaternion(**dict(zip("xyzw", map(float, d.head_xyzw[i]), strict=True))),
                        torso=Quaternion(**dict(zip("xyzw", map(float, d.torso_xyzw[i]), strict=True))),
                        gaze_target=d.gaze_at(float(t)),  # type: ignore[arg-type]
                    ),
                )
            onset_s += d.duration_s + TRIAL_GAP_S
        writer.finish()
    return path


def read_demonstrations(path: str | Path, namespace: str = DEFAULT_NAMESPACE) -> list[Demonstration]:
    """Read the demonstrations of an MCAP file written by :func:`write_demonstrations` (or by the
    recorder from such messages on the bus), validating every message against its model."""
    topics = {topic_of_model(model).key(namespace): kind for kind, model in MODELS.items()}
    trials: dict[str, DemonstrationTrial] = {}
    poses: dict[str, list[HumanPose]] = {}
    fixations: dict[str, list[GazeFixation]] = {}
    with Path(path).open("rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(topics=list(topics)):
            kind = topics[channel.topic]
            value = MODELS[kind].model_validate_json(message.data)
            if isinstance(value, DemonstrationTrial):
                trials[value.trial_id] = value
            elif isinstance(value, HumanPose):
                poses.setdefault(value.trial_id, []).append(value)
            elif isinstance(value, GazeFixation):
                fixations.setdefault(value.trial_id, []).append(value)
    if not trials:
        raise DemonstrationFileError(
            f"{str(path)!r} holds no {topic_of_model(DemonstrationTrial).name} messages in namespace {namespace!r}"
        )
    out = []
    for trial_id, trial in trials.items():
        frames = sorted(poses.get(trial_id, []), key=lambda p: p.header.stamp_ns)
        if len(frames) < 2:
            raise DemonstrationFileError(f"trial {trial_id!r} has {len(frames)} pose messages; need at least 2")
        onset = trial.header.stamp_ns
        out.append(
            Demonstration(
                action=Action(trial.action, trial.side),
                sample_rate_hz=trial.sample_rate_hz,
                wrist_m=np.array([p.wrist.to_list() for p in frames]),
                head_xyzw=np.array([p.head.to_list() for p in frames]),
                torso_xyzw=np.array([p.torso.to_list() for p in frames]),
                fixations=tuple(
                    Fixation(
                        f.target, (f.header.stamp_ns - onset) * 1e-9, (f.header.stamp_ns - onset) * 1e-9 + f.duration_s
                    )
                    for f in sorted(fixations.get(trial_id, []), key=lambda f: f.header.stamp_ns)
                ),
                trial_id=trial_id,
                source=trial.source,
                goal_m=np.array(trial.goal.to_list()) if trial.goal is not None else np.full(3, np.nan),
                seat_bearing_rad=trial.seat_bearing_rad if trial.seat_bearing_rad is not None else float("nan"),
            )
        )
    return out
