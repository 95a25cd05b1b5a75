"""Human motion models as versioned files: a NumPy ``.npz`` (no pickles).

Layout: ``format`` = ``"surrogate-human-motion"``, ``version`` = 1, ``n_components``,
``random_state``, ``actions`` (the action keys), ``sources``; per action ``a`` and part
``p`` in (``wrist``, ``head``, ``torso``): ``a/p/joint``, ``a/p/n_outputs``, ``a/p/time_range_s``,
``a/p/n_regressions`` and per regression ``i``: ``a/p/i/weights`` (k,), ``a/p/i/means`` (k, d),
``a/p/i/covariances`` (k, d, d), ``a/p/i/n_inputs``; ``a/head/mean_quaternion`` and
``a/torso/mean_quaternion`` (4,) ``[x, y, z, w]``; ``a/duration_s``, ``a/n_demonstrations``; per
action kind ``g`` with a gaze chain: ``gaze/g/<field>`` (:meth:`GazeChain.to_arrays`).
:func:`load_model` raises :class:`ModelFileError` naming what is wrong.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from services.motion.gaze_chain import GazeChain
from services.motion.gmr import GaussianMixtureRegression
from services.motion.human_model import ActionModel, HumanMotionModel
from services.motion.quaternion_regression import QuaternionTrajectoryModel
from services.motion.trajectory_model import TimeTrajectoryModel

MODEL_FORMAT = "surrogate-human-motion"
MODEL_VERSION = 1
PARTS = ("wrist", "head", "torso")


class ModelFileError(ValueError):
    """A missing, unreadable, truncated, corrupt or mismatched motion model file."""


def _trajectory_arrays(prefix: str, model: TimeTrajectoryModel) -> dict[str, np.ndarray]:
    out = {
        f"{prefix}/joint": np.array(model.joint),
        f"{prefix}/n_outputs": np.array(model.n_outputs_),
        f"{prefix}/time_range_s": model.time_range_s_,
        f"{prefix}/n_regressions": np.array(len(model.regressions_)),
    }
    for i, gmr in enumerate(model.regressions_):
        out.update(
            {
                f"{prefix}/{i}/weights": gmr.weights_,
                f"{prefix}/{i}/means": gmr.means_,
                f"{prefix}/{i}/covariances": gmr.covariances_,
                f"{prefix}/{i}/n_inputs": np.array(gmr.n_inputs_),
            }
        )
    return out


def save_model(path: str | Path, model: HumanMotionModel) -> Path:
    """Write a fitted :class:`HumanMotionModel` to ``path`` (``.npz``); returns the path."""
    if not hasattr(model, "actions_"):
        raise ValueError("the human motion model is not fitted")
    arrays: dict[str, np.ndarray] = {
        "format": np.array(MODEL_FORMAT),
        "version": np.array(MODEL_VERSION),
        "n_components": np.array(model.n_components),
        "random_state": np.array(model.random_state),
        "actions": np.array(sorted(model.actions_)),
        "sources": np.array(model.sources_),
    }
    for key, action in model.actions_.items():
        arrays.update(_trajectory_arrays(f"{key}/wrist", action.wrist))
        for part, q_model in (("head", action.head), ("torso", action.torso)):
            arrays.update(_trajectory_arrays(f"{key}/{part}", q_model.tangent_model_))
            arrays[f"{key}/{part}/mean_quaternion"] = q_model.mean_quaternion_
        arrays[f"{key}/duration_s"] = np.array(action.duration_s)
        arrays[f"{key}/n_demonstrations"] = np.array(model.n_demonstrations_[key])
    for kind, chain in model.gaze_chains_.items():
        arrays.update({f"gaze/{kind}/{k}": v for k, v in chain.to_arrays().items()})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as f:
        np.savez(f, **arrays)  # type: ignore[arg-type]
    return path


def _trajectory(data: dict[str, np.ndarray], prefix: str, n_components: int) -> TimeTrajectoryModel:
    model = TimeTrajectoryModel(n_components=n_components, joint=bool(data[f"{prefix}/joint"]))
    model.regressions_ = []
    for i in range(int(data[f"{prefix}/n_regressions"])):
        gmr = GaussianMixtureRegression(n_components)
        gmr.set_params_arrays(
            data[f"{prefix}/{i}/weights"],
            data[f"{prefix}/{i}/means"],
            data[f"{prefix}/{i}/covariances"],
            int(data[f"{prefix}/{i}/n_inputs"]),
        )
        model.regressions_.append(gmr)
    model.n_outputs_ = int(data[f"{prefix}/n_outputs"])
    model.time_range_s_ = np.asarray(data[f"{prefix}/time_range_s"], float)
    return model


def load_model(path: str | Path) -> HumanMotionModel:
    """Read a model file written by :func:`save_model`. Raises :class:`ModelFileError`."""
    path = Path(path)
    name = repr(str(path))
    if not path.is_file():
        raise ModelFileError(f"motion model file {name} does not exist")
    try:
        with np.load(path, allow_pickle=False) as f:
            data: dict[str, Any] = {k: f[k] for k in f.files}
    except Exception as exc:  # zip and npy errors of several kinds: truncated, corrupt
        raise ModelFileError(f"motion model file {name} is not a readable .npz (truncated or corrupt?): {exc}") from exc
    kind, version = str(data.get("format", "")), int(data.get("version", -1))
    if kind != MODEL_FORMAT or version != MODEL_VERSION:
        raise ModelFileError(f"{name} is format {kind!r} v{version}, expected {MODEL_FORMAT!r} v{MODEL_VERSION}")
    try:
        n_components = int(data["n_components"])
        model = HumanMotionModel(n_components, int(data["random_state"]))
        model.actions_, model.n_demonstrations_ = {}, {}
        for key in (str(a) for a in data["actions"]):
            parts = {p: _trajectory(data, f"{key}/{p}", n_components) for p in PARTS}
            head, torso = QuaternionTrajectoryModel(n_components), QuaternionTrajectoryModel(n_components)
            for q_model, part in ((head, "head"), (torso, "torso")):
                q_model.mean_quaternion_ = np.asarray(data[f"{key}/{part}/mean_quaternion"], float)
                q_model.tangent_model_ = parts[part]
            model.actions_[key] = ActionModel(parts["wrist"], head, torso, float(data[f"{key}/duration_s"]))
            model.n_demonstrations_[key] = int(data[f"{key}/n_demonstrations"])
        model.gaze_chains_ = {}
        for kind_name in sorted({k.split("/")[1] for k in data if k.startswith("gaze/")}):
            prefix = f"gaze/{kind_name}/"
            model.gaze_chains_[kind_name] = GazeChain.from_arrays(
                {k[len(prefix) :]: v for k, v in data.items() if k.startswith(prefix)}
            )
        model.sources_ = [str(s) for s in data["sources"]]
    except KeyError as exc:
        raise ModelFileError(f"{name} lacks the field {exc.args[0]!r}") from exc
    except ValueError as exc:
        raise ModelFileError(f"{name} holds inconsistent parameters: {exc}") from exc
    return model
