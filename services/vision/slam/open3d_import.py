"""Import Open3D where the system lacks libusb-1.0 (a fresh machine, no root).

``open3d-cpu``'s shared library links against libusb-1.0 (for RealSense cameras) and fails to
import without it; the ``libusb-package`` wheel ships that library, and loading it globally
before the first ``import open3d`` satisfies the link (FACTS.md).
"""

from __future__ import annotations

import ctypes
from types import ModuleType


def import_open3d() -> ModuleType:
    """The ``open3d`` module, with libusb-1.0 loaded first from the ``libusb-package`` wheel."""
    import libusb_package

    library = libusb_package.get_library_path()
    if library is None:
        raise ImportError("libusb-package ships no libusb-1.0 for this platform; install libusb-1.0 to use Open3D")
    ctypes.CDLL(str(library), mode=ctypes.RTLD_GLOBAL)
    import open3d

    return open3d
