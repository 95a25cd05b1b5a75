"""Invariants of the message contract: one type per key, immutable strict models, finite numbers,
JSON round trips that the exported JSON Schemas accept, and Foxglove's field layouts."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from pydantic import ValidationError

from schemas import export
from schemas.base import Header, Message, Pose, Quaternion, Time, Vector3
from schemas.bci import Attention, CalibrationCue, EegChunk, Intent, SsvepScores, Stimulus, StimulusSet
from schemas.foxglove import (
    CameraCalibration,
    CompressedImage,
    FrameTransform,
    FrameTransforms,
    PoseInFrame,
    PosesInFrame,
    RawImage,
)
from schemas.health import ServiceHealth
from schemas.lockstep import LockstepAck
from schemas.motion import DemonstrationTrial, GazeFixation, HumanPose
from schemas.planner import MotionGoal, MotionStatus, PlannerState
from schemas.registry import TOPICS, topic_for_key
from schemas.robot import (
    BaseVelocity,
    Clock,
    GraspCommand,
    GraspState,
    JointCommand,
    JointState,
    Odometry,
    SimState,
    Wrench,
)
from schemas.vision import Detection, Detections, MemorisedObject, MemorisedObjects

REPO = Path(__file__).resolve().parents[1]
H = Header(stamp_ns=1_500_000_123, frame_id="camera_optical", seq=7)
STAMP = {"header": H, "timestamp": Time.from_ns(H.stamp_ns), "frame_id": H.frame_id}
POSE = Pose(position=Vector3(x=0.5, y=-0.1, z=1.2), orientation=Quaternion(x=0.0, y=0.0, z=0.7071, w=0.7071))

SAMPLES: dict[type[Message], Message] = {
    Clock: Clock(header=H, real_time_factor=0.5, lockstep=True),
    SimState: SimState(header=H, scene={"base_mode": "free", "robot_x": 0.5}, nq=3, qpos=[0.0, 0.25, -1.0]),
    LockstepAck: LockstepAck(header=H, participant="head", period_ns=5_000_000),
    JointState: JointState(header=H, name=["neck_pitch", "neck_roll"], position=[0.1, -0.2], velocity=[0.0, 0.5]),
    JointCommand: JointCommand(header=H, group="head", name=["neck_pitch"], position=[0.3]),
    BaseVelocity: BaseVelocity(header=H, linear_mps=0.2, angular_radps=-0.1),
    Odometry: Odometry(header=H, pose=POSE, linear_mps=0.1, angular_radps=0.0),
    Wrench: Wrench(header=H, hand="left", force=Vector3(x=1.0), torque=Vector3(z=-0.2)),
    GraspCommand: GraspCommand(header=H, hand="right", action="grasp"),
    GraspState: GraspState(header=H, hand="right", holding="can"),
    RawImage: RawImage(**STAMP, width=2, height=2, encoding="rgb8", step=6, data=bytes(range(12))),
    CompressedImage: CompressedImage(**STAMP, format="jpeg", data=b"\xff\xd8\xff\xe0fake"),
    CameraCalibration: CameraCalibration(
        **STAMP,
        width=640,
        height=480,
        K=[500.0, 0, 319.5, 0, 500.0, 239.5, 0, 0, 1],
        P=[500.0, 0, 319.5, 0, 0, 500.0, 239.5, 0, 0, 0, 1, 0],
    ),
    FrameTransforms: FrameTransforms(
        header=H,
        transforms=[
            FrameTransform(
                timestamp=Time.from_ns(H.stamp_ns),
                parent_frame_id="base",
                child_frame_id="head",
                translation=Vector3(z=0.4),
                rotation=Quaternion(),
            )
        ],
    ),
    PoseInFrame: PoseInFrame(**STAMP, pose=POSE),
    EegChunk: EegChunk(
        header=H,
        sample_rate_hz=256.0,
        channel_names=["O1", "O2"],
        first_sample=512,
        data=[[1.5, -2.0, 0.25], [0.0, 3.0, -1.0]],
    ),
    StimulusSet: StimulusSet(
        header=H,
        set_id=3,
        stimuli=[
            Stimulus(id="can", frequency_hz=6.0, kind="object", target="can"),
            Stimulus(id="stop", frequency_hz=10.0, kind="stop", target="stop", region=[0.0, 0.0, 40.0, 40.0]),
        ],
    ),
    Attention: Attention(header=H, set_id=3, stimulus_id="can", frequency_hz=6.0, intention="select can"),
    CalibrationCue: CalibrationCue(header=H, set_id=1, trial=2, n_trials=24, stimulus_id="cal6", duration_s=5.0),
    SsvepScores: SsvepScores(
        header=H,
        set_id=3,
        decoder="fbcca",
        window_s=2.0,
        stimulus_ids=["can", "stop"],
        frequencies_hz=[6.0, 10.0],
        scores=[0.4, 0.1],
        normalized=[2.5, -0.3],
    ),
    Intent: Intent(
        header=H,
        set_id=3,
        stimulus_id="can",
        frequency_hz=6.0,
        kind="object",
        target="can",
        confidence=2.5,
        decoder="fbcca",
    ),
    Detections: Detections(
        header=H,
        detections=[
            Detection(object_id="can", kind="object", detector="aruco", pose=POSE, confidence=0.9, bbox=[1, 2, 3, 4]),
            Detection(
                object_id="user_head",
                kind="body_part",
                detector="aruco",
                pose=POSE,
                confidence=0.8,
                covariance=[1e-6 if i % 7 == 0 else 0.0 for i in range(36)],
                map_pose=POSE,
            ),
        ],
    ),
    MemorisedObjects: MemorisedObjects(
        header=Header(stamp_ns=H.stamp_ns, frame_id="map"),
        objects=[
            MemorisedObject(
                object_id="can",
                kind="object",
                pose=POSE,
                covariance=[1e-6 if i % 7 == 0 else 0.0 for i in range(36)],
                last_seen=Time.from_ns(H.stamp_ns),
                sightings=3,
                in_view=False,
            )
        ],
    ),
    PosesInFrame: PosesInFrame(**STAMP, poses=[POSE, POSE]),
    PlannerState: PlannerState(header=H, state="grasping", target="can"),
    MotionGoal: MotionGoal(
        header=H,
        goal_id="g1",
        limb="right_arm",
        style="human_like",
        action="give",
        side="centre",
        duration_s=2.0,
        pose=POSE,
    ),
    MotionStatus: MotionStatus(header=H, goal_id="g1", limb="right_arm", state="running", progress=0.5),
    ServiceHealth: ServiceHealth(header=H, service="sim", state="running", pid=1234, rejected={"k": 1}),
    DemonstrationTrial: DemonstrationTrial(
        header=H,
        trial_id="give_left-0-000",
        action="give",
        side="left",
        source="generated",
        sample_rate_hz=120.0,
        duration_s=1.5,
        goal=Vector3(x=0.4, y=0.2, z=-0.05),
    ),
    HumanPose: HumanPose(
        header=H,
        trial_id="give_left-0-000",
        wrist=Vector3(x=0.3, y=-0.2, z=-0.3),
        head=Quaternion(z=0.1, w=0.995),
        torso=Quaternion(),
        gaze_target="face",
    ),
    GazeFixation: GazeFixation(header=H, trial_id="give_left-0-000", target="hand", duration_s=0.35),
}

REGISTERED = sorted({t.model for t in TOPICS}, key=lambda m: m.schema_name)


def _all_message_types() -> list[type[Message]]:
    seen: list[type[Message]] = []
    stack: list[type[Message]] = [Message]
    while stack:
        cls = stack.pop()
        for sub in cls.__subclasses__():
            if sub not in seen and sub.__module__.startswith("schemas."):
                seen.append(sub)
                stack.append(sub)
    return seen


def _schema(model: type[Message]) -> dict[str, Any]:
    """The exported schema of a registered model; a model no key carries now (``RawImage``, kept
    for decoding older recordings) is not exported, so its schema comes from pydantic."""
    path = REPO / export.JSON_DIR / f"{model.schema_name}.json"
    return json.loads(path.read_text()) if path.exists() else model.model_json_schema()


def test_every_registered_model_has_a_sample() -> None:
    missing = [m.__name__ for m in REGISTERED if m not in SAMPLES]
    assert not missing, f"add a sample message to SAMPLES for {missing}"


# -- keys --------------------------------------------------------------------------------------
def _instance_params(t: Any) -> list[str | None]:
    if t.placeholder is None:
        return [None]
    return list(t.choices) if t.choices is not None else ["sim", "recorder", "probe_2"]


@pytest.mark.parametrize("namespace", ["surrogate", "robot_2", "lab/robot-a"])
def test_every_instance_key_maps_back_to_exactly_its_topic(namespace: str) -> None:
    for t in TOPICS:
        for param in _instance_params(t):
            key = t.key(namespace, param)
            assert topic_for_key(key, namespace) is t, key
            assert [other.name for other in TOPICS if other.match(key.removeprefix(namespace + "/")) is not False] == [
                t.name
            ]


def test_every_command_key_has_exactly_one_owner() -> None:
    """A command moves the robot: each ``cmd/`` key (each instance of one with a placeholder) is
    published by one service, named in the registry; the planner's velocity request is its own key."""
    for t in TOPICS:
        if not t.name.startswith("cmd/"):
            continue
        for param in t.choices or (None,):
            owner = t.owner(param)
            assert owner and "," not in owner and owner != "*", f"{t.name} [{param}] has owner {owner!r}"
    assert topic_named("cmd/base_velocity").owner() == "walking"
    assert topic_named("planner/base_velocity").owner() == "planner"
    assert topic_named("cmd/joints/{group}").owner("left_arm") == "arm"


def topic_named(name: str):  # type: ignore[no-untyped-def]
    return next(t for t in TOPICS if t.name == name)


def test_topic_names_are_unique() -> None:
    names = [t.name for t in TOPICS]
    assert len(names) == len(set(names))


# -- models ------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", _all_message_types(), ids=lambda m: m.__name__)
def test_model_is_frozen_and_forbids_extra_fields(model: type[Message]) -> None:
    assert model.model_config.get("frozen") is True, f"{model.__name__} is not frozen"
    assert model.model_config.get("extra") == "forbid", f"{model.__name__} accepts unknown fields"
    assert model.model_config.get("allow_inf_nan") is False, f"{model.__name__} accepts NaN/inf"


@pytest.mark.parametrize("model", REGISTERED, ids=lambda m: m.__name__)
def test_sample_is_immutable_and_rejects_unknown_fields(model: type[Message]) -> None:
    sample = SAMPLES[model]
    field = next(iter(model.model_fields))
    with pytest.raises(ValidationError, match="frozen"):
        setattr(sample, field, getattr(sample, field))
    data = json.loads(sample.model_dump_json())
    data["unexpected_field"] = 1
    with pytest.raises(ValidationError, match="unexpected_field"):
        model.model_validate_json(json.dumps(data))


@pytest.mark.parametrize("model", REGISTERED, ids=lambda m: m.__name__)
def test_json_round_trip_is_identity_and_matches_exported_schema(model: type[Message]) -> None:
    sample = SAMPLES[model]
    wire = sample.model_dump_json()
    again = model.model_validate_json(wire)
    assert again == sample
    assert again.model_dump_json() == wire
    jsonschema.Draft202012Validator(_schema(model)).validate(json.loads(wire))


@pytest.mark.parametrize("model", REGISTERED, ids=lambda m: m.__name__)
def test_exported_schema_rejects_what_the_model_rejects(model: type[Message]) -> None:
    validator = jsonschema.Draft202012Validator(_schema(model))
    data = json.loads(SAMPLES[model].model_dump_json())
    assert not validator.is_valid({**data, "unexpected_field": 1})
    assert not validator.is_valid({k: v for k, v in data.items() if k != "header"})


def _float_paths(node: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    if isinstance(node, float):
        return [path]
    if isinstance(node, dict):
        return [p for k, v in node.items() for p in _float_paths(v, (*path, k))]
    if isinstance(node, list):
        return [p for i, v in enumerate(node) for p in _float_paths(v, (*path, i))]
    return []


def _replaced(node: Any, path: tuple[Any, ...], value: float) -> Any:
    if not path:
        return value
    head, rest = path[0], path[1:]
    if isinstance(node, dict):
        return {**node, head: _replaced(node[head], rest, value)}
    return [_replaced(v, rest, value) if i == head else v for i, v in enumerate(node)]


@pytest.mark.parametrize(
    "model", [m for m in REGISTERED if _float_paths(json.loads(SAMPLES[m].model_dump_json()))], ids=lambda m: m.__name__
)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
def test_non_finite_numbers_are_rejected_everywhere(model: type[Message], bad: float) -> None:
    data = json.loads(SAMPLES[model].model_dump_json())
    for path in _float_paths(data):
        text = json.dumps(_replaced(data, path, bad))  # json.dumps writes NaN / Infinity literals
        with pytest.raises(ValidationError):
            model.model_validate_json(text)
        with pytest.raises(ValidationError):
            model.model_validate(_replaced(data, path, bad))


# -- Foxglove layouts ----------------------------------------------------------------------------
# Field names and JSON types of Foxglove's well-known schemas, as in foxglove-sdk
# schemas/jsonschema/{RawImage,CompressedImage,CameraCalibration,FrameTransforms,PoseInFrame}.json.
TIME = {"sec": "integer", "nsec": "integer"}
VECTOR3 = {"x": "number", "y": "number", "z": "number"}
QUATERNION = {"x": "number", "y": "number", "z": "number", "w": "number"}
FOXGLOVE: dict[type[Message], dict[str, Any]] = {
    RawImage: {
        "timestamp": TIME,
        "frame_id": "string",
        "width": "integer",
        "height": "integer",
        "encoding": "string",
        "step": "integer",
        "data": "base64",
    },
    CompressedImage: {"timestamp": TIME, "frame_id": "string", "data": "base64", "format": "string"},
    CameraCalibration: {
        "timestamp": TIME,
        "frame_id": "string",
        "width": "integer",
        "height": "integer",
        "distortion_model": "string",
        "D": ["number"],
        "K": ["number"],
        "R": ["number"],
        "P": ["number"],
    },
    FrameTransforms: {
        "transforms": [
            {
                "timestamp": TIME,
                "parent_frame_id": "string",
                "child_frame_id": "string",
                "translation": VECTOR3,
                "rotation": QUATERNION,
            }
        ]
    },
    PoseInFrame: {"timestamp": TIME, "frame_id": "string", "pose": {"position": VECTOR3, "orientation": QUATERNION}},
    PosesInFrame: {
        "timestamp": TIME,
        "frame_id": "string",
        "poses": [{"position": VECTOR3, "orientation": QUATERNION}],
    },
}
FIXED_LENGTHS = {(CameraCalibration, "K"): 9, (CameraCalibration, "R"): 9, (CameraCalibration, "P"): 12}


def _resolve(schema: dict[str, Any], node: dict[str, Any]) -> dict[str, Any]:
    while "$ref" in node:
        node = schema["$defs"][node["$ref"].removeprefix("#/$defs/")]
    return node


def _check_layout(schema: dict[str, Any], node: dict[str, Any], expected: Any, where: str) -> None:
    node = _resolve(schema, node)
    if isinstance(expected, dict):
        assert node.get("type") == "object", f"{where}: expected an object, schema says {node.get('type')}"
        for name, sub in expected.items():
            assert name in node["properties"], f"{where}: Foxglove field {name!r} is missing"
            _check_layout(schema, node["properties"][name], sub, f"{where}.{name}")
    elif isinstance(expected, list):
        assert node.get("type") == "array", f"{where}: expected an array"
        _check_layout(schema, node["items"], expected[0], f"{where}[]")
    elif expected == "base64":
        assert node == {"type": "string", "contentEncoding": "base64"} or (
            node.get("type") == "string" and node.get("contentEncoding") == "base64"
        ), f"{where}: expected a base64 string, schema says {node}"
    elif expected == "number":
        assert node.get("type") in ("number", "integer"), f"{where}: expected a number, schema says {node}"
    else:
        assert node.get("type") == expected, f"{where}: expected {expected}, schema says {node}"


@pytest.mark.parametrize("model", list(FOXGLOVE), ids=lambda m: m.__name__)
def test_foxglove_layout_in_schema_and_on_the_wire(model: type[Message]) -> None:
    assert model.schema_name == f"foxglove.{model.__name__}"
    schema = _schema(model)
    _check_layout(schema, schema, FOXGLOVE[model], model.schema_name)
    wire = json.loads(SAMPLES[model].model_dump_json())

    def check_value(value: Any, expected: Any, where: str) -> None:
        if isinstance(expected, dict):
            assert isinstance(value, dict), where
            for name, sub in expected.items():
                assert name in value, f"{where}: {name!r} absent from the serialised message"
                check_value(value[name], sub, f"{where}.{name}")
        elif isinstance(expected, list):
            assert isinstance(value, list), where
            for item in value:
                check_value(item, expected[0], where + "[]")
        else:
            python = {"integer": int, "string": str, "base64": str, "number": (int, float)}[expected]
            assert isinstance(value, python) and not isinstance(value, bool), f"{where}: {value!r}"

    check_value(wire, FOXGLOVE[model], model.schema_name)
    for (owner, name), length in FIXED_LENGTHS.items():
        if owner is model:
            assert len(wire[name]) == length


def test_base64_data_decodes_to_the_original_bytes() -> None:
    import base64

    image = SAMPLES[RawImage]
    assert isinstance(image, RawImage)
    wire = json.loads(image.model_dump_json())
    assert base64.b64decode(wire["data"]) == image.data


def test_binary_data_uses_the_standard_base64_alphabet() -> None:
    """JSON Schema's ``contentEncoding: base64`` and Foxglove's decoders read RFC 4648's standard
    alphabet; pydantic's own bytes serialiser writes the URL-safe one (``-_`` for ``+/``), which
    a strict decoder rejects. Bytes 0xfb 0xff 0xfe are ``+//+`` in the standard alphabet."""
    import base64

    image = SAMPLES[RawImage]
    assert isinstance(image, RawImage)
    tricky = image.model_copy(update={"data": bytes([0xFB, 0xFF, 0xFE]) * 4})
    wire = json.loads(tricky.model_dump_json())
    assert wire["data"] == "+//+" * 4
    assert base64.b64decode(wire["data"], validate=True) == tricky.data
    # recordings written before the fix (URL-safe) still decode to the same bytes
    old = json.dumps({**wire, "data": "-__-" * 4})
    assert RawImage.model_validate_json(old).data == tricky.data
