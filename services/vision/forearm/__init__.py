"""The user's forearm from the head camera's point cloud (seed 001, section III-A.3).

A template recorded once from the simulator (:mod:`.template`, :mod:`.template_recording`) is
registered on a crop around the user (:mod:`.crop`) with normals, FPFH features, RANSAC on
feature matches and ICP (:mod:`.registration`), then tracked with ICP from the previous pose
(:mod:`.tracker`). Pure modules: numpy, scipy, Open3D (through :mod:`services.vision.open3d_loader`)
and, for recording and evaluation only, MuJoCo. See ``docs/vision_forearm.md``.
"""
