"""The Foxglove layout shipped in ``compose/foxglove/surrogate-layout.json``, built with the
SDK's ``foxglove.layouts`` types (so its field names are the app's) from the registry's keys.

Topics are full keys (``<namespace>/sim/tf``), as both the bridge and the recorder name them,
so the one layout serves a live connection and a recording. Panels: the HMD view with its
stimuli, the head camera and its depth, a 3D scene (the iCub drawn from its URDF and moved by
``sim/tf``, ground truth, the camera pose and remembered objects from vision), the base path
(odometry and ground truth, x against y), SSVEP scores and joint states.
"""

from __future__ import annotations

import json
from pathlib import Path

import foxglove.layouts as fl

from schemas.registry import TRUTH_ENTITIES, topic
from services.foxglove.assets import http_url

LAYOUT_PATH = Path("compose/foxglove/surrogate-layout.json")
ASSETS_PORT = 8766
PLOTTED_JOINTS = (
    "neck_pitch",
    "neck_yaw",
    "torso_pitch",
    "r_shoulder_pitch",
    "r_elbow",
    "l_shoulder_pitch",
    "l_elbow",
)
"""Joints whose positions the joint-state plot shows (by name: the message's order may change)."""
STIMULI = 4


def _image(title: str, image_topic: str, calibration_topic: str | None = None, depth: bool = False) -> fl.ImagePanel:
    mode = fl.ImageModeConfig(image_topic=image_topic, calibration_topic=calibration_topic)
    if depth:
        mode = fl.ImageModeConfig(
            image_topic=image_topic, color_mode="colormap", color_map="turbo", min_value=0.3, max_value=4.0
        )
    return fl.ImagePanel(title=title, config=fl.ImageConfig(image_mode=mode))


def _scene(namespace: str) -> fl.ThreeDeePanel:
    topics: dict[str, fl.BaseRendererTopicSettings] = {
        topic("vision/camera_pose").key(namespace): fl.BaseRendererPoseTopicSettings(
            visible=True, type="axis", axis_scale=0.3
        ),
        topic("vision/object_poses").key(namespace): fl.BaseRendererPosesTopicSettings(visible=True, type="axis"),
        topic("sim/camera/info").key(namespace): fl.BaseRendererCameraTopicSettings(visible=True, distance=0.5),
    }
    for entity in TRUTH_ENTITIES:
        topics[topic("truth/{entity}").key(namespace, entity)] = fl.BaseRendererPoseTopicSettings(
            visible=True, type="axis", axis_scale=0.15
        )
    robot = fl.BaseRendererUrdfLayerSettings(
        visible=True,
        layer_id="foxglove.Urdf",
        instance_id="icub",
        label="iCub (URDF)",
        source_type="url",
        url=http_url("localhost", ASSETS_PORT),
        display_mode="visual",
        control_mode="transforms",
        order=1,
    )
    grid = fl.BaseRendererGridLayerSettings(
        visible=True, layer_id="foxglove.Grid", instance_id="floor", label="Floor", frame_id="world", order=2
    )
    return fl.ThreeDeePanel(
        title="Robot, ground truth and vision",
        config=fl.ThreeDeeConfig(
            follow_tf="base",
            fixed_frame="world",
            follow_mode="follow-position",
            layers={"icub": robot, "floor": grid},
            topics=topics,
        ),
    )


def _base_path(namespace: str) -> fl.PlotPanel:
    odom, truth = topic("sim/odom").key(namespace), topic("truth/{entity}").key(namespace, "base")
    return fl.PlotPanel(
        title="Base path (x → y) [m]",
        config=fl.PlotConfig(
            x_axis_val="custom",
            x_axis_path=fl.PlotXAxisPath(value=f"{truth}.pose.position.x"),
            paths=[
                fl.PlotSeries(value=f"{truth}.pose.position.y", label="ground truth (world)"),
                fl.PlotSeries(
                    value=f"{odom}.pose.position.y", x_value_path=f"{odom}.pose.position.x", label="odometry (odom)"
                ),
            ],
            show_legend=True,
        ),
    )


def _scores(namespace: str) -> fl.PlotPanel:
    scores = topic("bci/scores").key(namespace)
    return fl.PlotPanel(
        title="SSVEP scores (normalised) by stimulus",
        config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=f"{scores}.normalized[{i}]", label=f"stimulus {i}") for i in range(STIMULI)],
            show_legend=True,
            following_view_width=30.0,
        ),
    )


def _joints(namespace: str) -> fl.PlotPanel:
    joints = topic("sim/joint_states").key(namespace)
    return fl.PlotPanel(
        title="Joint positions [rad]",
        config=fl.PlotConfig(
            paths=[
                fl.PlotSeries(value=f'{joints}.position[:]{{name=="{name}"}}', label=name) for name in PLOTTED_JOINTS
            ],
            show_legend=True,
            following_view_width=30.0,
        ),
    )


def build_layout(namespace: str = "surrogate") -> fl.Layout:
    views = fl.SplitContainer(
        direction="column",
        items=[
            fl.SplitItem(content=_image("HMD view with stimuli", topic("ui/view").key(namespace))),
            fl.SplitItem(
                content=fl.SplitContainer(
                    direction="row",
                    items=[
                        fl.SplitItem(
                            content=_image(
                                "Head camera",
                                topic("sim/camera/rgb").key(namespace),
                                topic("sim/camera/info").key(namespace),
                            )
                        ),
                        fl.SplitItem(content=_image("Depth", topic("sim/camera/depth").key(namespace), depth=True)),
                    ],
                )
            ),
        ],
    )
    plots = fl.TabContainer(
        tabs=[
            fl.TabItem(title="SSVEP", content=_scores(namespace)),
            fl.TabItem(title="Joints", content=_joints(namespace)),
            fl.TabItem(title="Base path", content=_base_path(namespace)),
        ]
    )
    right = fl.SplitContainer(
        direction="column",
        items=[fl.SplitItem(proportion=2, content=_scene(namespace)), fl.SplitItem(content=plots)],
    )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row", items=[fl.SplitItem(content=views), fl.SplitItem(proportion=1.3, content=right)]
        )
    )


def layout_json(namespace: str = "surrogate") -> str:
    """The layout as the JSON Foxglove imports (*Layouts → Import from file*), newline-terminated."""
    return json.dumps(json.loads(build_layout(namespace).to_json()), indent=2) + "\n"
