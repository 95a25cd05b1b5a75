"""LSL on this machine's loopback only, for tests: liblsl discovers streams by multicast/broadcast by
default, which a machine without a network beyond loopback may not carry. Importing this module
writes an ``lsl_api.cfg`` (``ResolveScope = machine``, ``KnownPeers = {127.0.0.1}``, IPv4 only)
and points ``LSLAPICFG`` at it, for this process and the services it starts; liblsl reads the file
once, at its first use in a process, so import this before any ``pylsl`` call."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

LSL_API_CFG = """\
[ports]
IPv6 = disable

[multicast]
ResolveScope = machine

[lab]
KnownPeers = {127.0.0.1}

[log]
level = -2
"""


def loopback_config() -> Path:
    path = Path(tempfile.gettempdir()) / f"surrogate-lsl-{os.getuid()}" / "lsl_api.cfg"
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != LSL_API_CFG:
        path.write_text(LSL_API_CFG)
    return path


os.environ["LSLAPICFG"] = str(loopback_config())
