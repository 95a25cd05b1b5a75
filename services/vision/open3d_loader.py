"""Open3D, imported the one way that works on a fresh machine without root.

The ``open3d-cpu`` wheel links against the shared library libusb-1.0 (for its RealSense
support), which a minimal system lacks; ``import open3d`` then fails with ``libusb-1.0.so.0:
cannot open shared object file``. The ``libusb-package`` wheel ships that library: loading it
with ``RTLD_GLOBAL`` before the import satisfies the dependency (``FACTS.md``). Every module that
uses Open3D gets it from here::

    from services.vision.open3d_loader import o3d          # at import time
    o3d = import_open3d()                                   # or when first needed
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


o3d = import_open3d()

__all__ = ["import_open3d", "o3d"]
