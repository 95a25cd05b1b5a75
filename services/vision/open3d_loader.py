"""Open3D, imported the one way that works on a fresh machine without root.

The ``open3d-cpu`` wheel links against the shared library libusb-1.0 (for its RealSense
support), which a minimal system lacks; ``import open3d`` then fails with ``libusb-1.0.so.0:
cannot open shared object file``. The ``libusb-package`` wheel ships that library: loading it
with ``RTLD_GLOBAL`` before the import satisfies the dependency (``FACTS.md``). Every module that
uses Open3D imports it from here::

    from services.vision.open3d_loader import o3d
"""

from __future__ import annotations

import ctypes

import libusb_package

ctypes.CDLL(str(libusb_package.get_library_path()), mode=ctypes.RTLD_GLOBAL)

import open3d as o3d  # noqa: E402  (must follow the libusb load above)

__all__ = ["o3d"]
