"""Is this file an MCAP recording at all? Checked before a recording is read, recovered or
replayed, so a wrong path fails at once with the reason instead of yielding nothing."""

from __future__ import annotations

from pathlib import Path

from mcap.opcode import Opcode

MCAP_MAGIC = b"\x89MCAP0\r\n"
"""The 8 bytes every MCAP file starts (and, once complete, ends) with."""


class NotARecording(ValueError):
    """A path that is missing, empty or not MCAP; the message says which and what was found."""


def check_recording(path: Path) -> None:
    """Raise :class:`NotARecording` unless ``path`` is a file that starts like an MCAP file
    (magic, then a Header record). Reads 9 bytes; says nothing about how much of it is intact."""
    if not path.exists():
        raise NotARecording(f"{path}: no such file")
    if not path.is_file():
        raise NotARecording(f"{path}: not a regular file (a recording is one .mcap file)")
    size = path.stat().st_size
    if size == 0:
        raise NotARecording(f"{path}: empty file (0 bytes), not an MCAP recording")
    with open(path, "rb") as stream:
        start = stream.read(len(MCAP_MAGIC) + 1)
    if start[: len(MCAP_MAGIC)] != MCAP_MAGIC:
        what = "too short" if MCAP_MAGIC.startswith(start) else f"starts with {start[:8]!r}"
        raise NotARecording(f"{path}: not an MCAP file ({what}, {size} bytes; an MCAP file starts with {MCAP_MAGIC!r})")
    if len(start) > len(MCAP_MAGIC) and start[len(MCAP_MAGIC)] != Opcode.HEADER:
        raise NotARecording(
            f"{path}: MCAP magic followed by record opcode 0x{start[len(MCAP_MAGIC)]:02x}, "
            f"expected a Header record (0x{Opcode.HEADER:02x})"
        )
