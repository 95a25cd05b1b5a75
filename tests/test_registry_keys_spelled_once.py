"""Keys are spelled only in ``schemas/registry.py``: no Python source outside ``schemas/`` and
``tests/`` may hold a string literal that is a registry topic name, a topic glob, a concrete key,
or a hand-built ``…/health/…`` or ``…/srv/…`` key.

One use of a topic name is allowed: as the first argument of a registry lookup
(``bus.subscribe("sim/clock")``, ``bus.publisher(...)``, ``topic(...)``, ``key_for(...)``).
That is the registry's own API (``docs/architecture.md``: services name topics by their registry
name); a misspelled or renamed topic raises ``KeyError_`` at that call, whereas a name compared
with ``==``, a glob such as ``"diag/*"`` or an f-string key goes wrong silently.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass

from conftest import REPO

from schemas.registry import DEFAULT_NAMESPACE, HEALTH_PREFIX, SERVICE_PREFIX, TOPICS

SCANNED = ("services", "benchmarks", "sim")
LOOKUPS = {"subscribe", "publisher", "topic", "key_for"}
"""Calls whose first argument is a registry topic name, checked by the registry at the call."""

ALLOWED: dict[tuple[str, str], str] = {
    ("benchmarks/recorder_throughput.py", "sim/camera/rgb"): "KINDS: names passed to topic() where used",
    ("benchmarks/recorder_throughput.py", "sim/joint_states"): "KINDS: names passed to topic() where used",
}
"""(file, literal) → why it stays. Files the lead is editing are listed here for the lead to fix."""


@dataclass(frozen=True)
class Spelling:
    path: str
    line: int
    text: str


def _is_topic_spelling(text: str) -> bool:
    name = text.removeprefix(DEFAULT_NAMESPACE + "/")
    for t in TOPICS:
        if name in (t.name, t.name_glob) or t.match(name) is not False:
            return True
    return name.startswith((f"{HEALTH_PREFIX}/", f"{SERVICE_PREFIX}/"))


def _is_hand_built(node: ast.JoinedStr) -> bool:
    """An f-string such as ``f"{ns}/health/{service}"`` or ``f"{ns}/sim/clock"``."""
    parts = [v.value for v in node.values if isinstance(v, ast.Constant) and isinstance(v.value, str)]
    for part in parts:
        if f"/{HEALTH_PREFIX}/" in part or f"/{SERVICE_PREFIX}/" in part:
            return True
        if part.startswith("/") and _is_topic_spelling(part[1:].rstrip("/")):
            return True
    return False


def _docstrings(tree: ast.AST) -> set[int]:
    ids: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                ids.add(id(first.value))
        # attribute docstrings: a bare string statement after an assignment
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
            ids.add(id(node.value))
    return ids


def _lookup_arguments(tree: ast.AST) -> set[int]:
    ids: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and node.args:
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else ""
            if name in LOOKUPS and isinstance(node.args[0], ast.Constant):
                ids.add(id(node.args[0]))
    return ids


def spellings(source: str, path: str) -> list[Spelling]:
    """Every key spelled in ``source`` outside the registry's lookups."""
    tree = ast.parse(source)
    skip = _docstrings(tree) | _lookup_arguments(tree)
    inside_fstrings = {
        id(v) for node in ast.walk(tree) if isinstance(node, ast.JoinedStr) for v in node.values
    }  # their constant parts are judged with the f-string
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.JoinedStr) and _is_hand_built(node):
            found.append(Spelling(path, node.lineno, ast.unparse(node)))
        elif (
            isinstance(node, ast.Constant)
            and isinstance(node.value, str)
            and id(node) not in skip
            and id(node) not in inside_fstrings
            and _is_topic_spelling(node.value)
        ):
            found.append(Spelling(path, node.lineno, node.value))
    return found


def test_the_scanner_catches_each_way_of_spelling_a_key() -> None:
    source = '''
def f(bus, ns, service, name):
    """Docstrings may mention ``<ns>/health/<service>`` and sim/clock."""
    bus.subscribe("sim/clock")               # a registry lookup: allowed
    pub = bus.publisher("cmd/joints/{group}", "head")
    token = f"{ns}/health/{service}"         # hand-built liveliness key
    endpoint = f"{ns}/srv/{name}"            # hand-built query key
    clock = f"{ns}/sim/clock"                # hand-built topic key
    if name == "sim/clock":                  # a name compared by hand
        pass
    exclude = ["diag/*"]                     # a topic glob
    key = "surrogate/cmd/joints/head"        # a concrete key
    log = "sim/clock every 10 ms"            # prose, not a key
'''
    found = {s.text for s in spellings(source, "example.py")}
    assert found == {
        "f'{ns}/health/{service}'",
        "f'{ns}/srv/{name}'",
        "f'{ns}/sim/clock'",
        "sim/clock",
        "diag/*",
        "surrogate/cmd/joints/head",
    }


def test_no_key_is_spelled_outside_the_registry() -> None:
    found: list[Spelling] = []
    for folder in SCANNED:
        for path in sorted((REPO / folder).rglob("*.py")):
            relative = path.relative_to(REPO).as_posix()
            found += [s for s in spellings(path.read_text(), relative) if (relative, s.text) not in ALLOWED]
    listing = "\n".join(f"  {s.path}:{s.line}: {s.text}" for s in found)
    assert not found, (
        "keys spelled outside schemas/registry.py (use its topics, health_key, service_key, "
        f"CLOCK_TOPIC, Topic.name_glob):\n{listing}"
    )


def test_the_allow_list_holds_no_stale_entries() -> None:
    for (relative, text), why in ALLOWED.items():
        spelled = {s.text for s in spellings((REPO / relative).read_text(), relative)}
        assert text in spelled, f"{relative}: {text!r} is no longer spelled there ({why}); remove it from ALLOWED"


def test_registry_helpers_build_the_keys_the_scanner_refuses() -> None:
    from schemas.registry import CLOCK_TOPIC, HEARTBEAT_TOPIC, health_key, service_key, topic

    assert health_key("sim", "robot2") == f"robot2/{HEALTH_PREFIX}/sim"
    assert service_key("sim_snapshot", "robot2") == f"robot2/{SERVICE_PREFIX}/sim_snapshot"
    assert topic(HEARTBEAT_TOPIC).name_glob == topic(HEARTBEAT_TOPIC).wildcard("x").removeprefix("x/")
    assert topic(CLOCK_TOPIC).name_glob == CLOCK_TOPIC  # no placeholder: the glob is the name
