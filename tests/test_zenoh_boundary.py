"""``services/bus.py`` is the only module of Surrogate that imports zenoh (docs/architecture.md):
every other module reaches the bus through :class:`services.bus_api.Bus`."""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BOUNDARY = REPO / "services" / "bus.py"


def _imports_zenoh(path: Path) -> bool:
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import) and any(a.name.split(".")[0] == "zenoh" for a in node.names):
            return True
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "zenoh":
            return True
    return False


def test_only_the_bus_module_imports_zenoh() -> None:
    offenders = [
        str(path.relative_to(REPO))
        for folder in ("services", "schemas", "sim")
        for path in sorted((REPO / folder).rglob("*.py"))
        if path != BOUNDARY and _imports_zenoh(path)
    ]
    assert offenders == [], f"zenoh imported outside services/bus.py: {offenders}"
    assert _imports_zenoh(BOUNDARY)
