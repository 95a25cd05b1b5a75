"""Stack files: the services of one scenario, how to start them, when they are ready, how to
restart and stop them. Validated with pydantic so a typo fails at load time with its location.

A stack file (``compose/<stack>.yaml``)::

    name: backbone
    description: router and recorder
    env: {SURROGATE_LOG: INFO}            # for every service
    services:
      router:
        command: [surrogate, router, --listen, "${SURROGATE_CONNECT}"]
        ready: {wait: tcp, endpoint: "${SURROGATE_CONNECT}"}
        restart: {policy: always}
      recorder:
        command: [surrogate, record]
        depends_on: [router]
        stop_last: true                   # stopped after every service that does not feed it

``${VAR}`` and ``${VAR:-default}`` in commands, env values and endpoints expand from the
supervisor's environment (which holds ``SURROGATE_CONNECT`` and ``SURROGATE_NAMESPACE``).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

SERVICE_NAME = re.compile(r"^[a-z0-9_]+$")
_VARIABLE = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)(?::-([^}]*))?\}")


class StackError(ValueError):
    """A stack file that cannot be used: unreadable, malformed, or inconsistent."""


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class RestartPolicy(_Strict):
    """When a service that exited is started again, and how long to wait before each attempt.

    The delay before the n-th consecutive restart is ``min(backoff_max_s, backoff_initial_s * 2**(n-1))``;
    a run that lasted ``reset_after_s`` or longer resets n. After ``max_restarts`` consecutive
    restarts the service is left stopped (``None``: never give up).
    """

    policy: Literal["always", "on-failure", "never"] = "on-failure"
    """``on-failure``: restart after a non-zero exit (a crash, a signal); ``always``: also after exit 0."""
    backoff_initial_s: Annotated[float, Field(ge=0)] = 0.1
    backoff_max_s: Annotated[float, Field(ge=0)] = 5.0
    max_restarts: Annotated[int, Field(ge=0)] | None = 10
    reset_after_s: Annotated[float, Field(gt=0)] = 10.0

    @model_validator(mode="after")
    def _check_backoff(self) -> RestartPolicy:
        if self.backoff_max_s < self.backoff_initial_s:
            raise ValueError(f"backoff_max_s ({self.backoff_max_s}) < backoff_initial_s ({self.backoff_initial_s})")
        return self


class Readiness(_Strict):
    """How the supervisor knows a started service is ready for the services that depend on it.

    - ``liveliness`` (default): the service's liveliness token ``<ns>/health/<token>`` is present
      (``token`` defaults to the service's name);
    - ``tcp``: something accepts TCP connections at ``endpoint`` (``tcp/HOST:PORT``; the router);
    - ``none``: ready as soon as it is started.
    """

    wait: Literal["liveliness", "tcp", "none"] = "liveliness"
    token: str | None = None
    endpoint: str | None = None
    timeout_s: Annotated[float, Field(gt=0)] = 30.0

    @model_validator(mode="after")
    def _check_fields(self) -> Readiness:
        if self.wait == "tcp" and not self.endpoint:
            raise ValueError("wait: tcp needs an endpoint such as tcp/127.0.0.1:7447")
        if self.wait != "tcp" and self.endpoint is not None:
            raise ValueError(f"endpoint is only used with wait: tcp (wait is {self.wait!r})")
        if self.wait != "liveliness" and self.token is not None:
            raise ValueError(f"token is only used with wait: liveliness (wait is {self.wait!r})")
        if self.token is not None and not SERVICE_NAME.match(self.token):
            raise ValueError(f"token {self.token!r} must be lower-case letters, digits, _")
        return self


class ServiceSpec(_Strict):
    """One service of a stack: a command run as its own OS process."""

    command: Annotated[list[str], Field(min_length=1)]
    """argv; a leading ``surrogate`` or ``python`` runs with the supervisor's interpreter."""
    env: dict[str, str] = {}
    depends_on: list[str] = []
    ready: Readiness = Readiness()
    restart: RestartPolicy = RestartPolicy()
    stop_timeout_s: Annotated[float, Field(gt=0)] = 5.0
    """Grace between SIGTERM and SIGKILL when stopping."""
    stop_last: bool = False
    """Stop after every service that is not one of its own dependencies (the recorder, so it
    records until the end and closes its file)."""
    only_without: list[str] = []
    """Run only when none of these services is part of the run (a stand-in: a clock source
    when the simulator is left out or is not in the stack at all)."""
    only_with: list[str] = []
    """Run only when all of these services are part of the run (the camera renders the sim's
    state: without the sim it has nothing to do)."""
    description: str = ""


class Stack(_Strict):
    """A whole scenario: services keyed by name, in the order the file lists them."""

    name: str = ""
    description: str = ""
    working_dir: str = ".."
    """Where services run, relative to the stack file (default: the folder above ``compose/``,
    so paths in commands are relative to the repository)."""
    env: dict[str, str] = {}
    services: Annotated[dict[str, ServiceSpec], Field(min_length=1)]

    @model_validator(mode="after")
    def _check_graph(self) -> Stack:
        for name, spec in self.services.items():
            if not SERVICE_NAME.match(name):
                raise ValueError(
                    f"service name {name!r} must be lower-case letters, digits, _ (it names a liveliness token)"
                )
            unknown = [d for d in spec.depends_on if d not in self.services]
            if unknown:
                raise ValueError(
                    f"service {name!r} depends on unknown service(s) {unknown}; known: {list(self.services)}"
                )
            if name in spec.depends_on:
                raise ValueError(f"service {name!r} depends on itself")
        cycle = find_cycle({n: s.depends_on for n, s in self.services.items()})
        if cycle:
            raise ValueError("dependency cycle: " + " -> ".join(cycle))
        return self

    def token_of(self, name: str) -> str:
        """The liveliness token a service declares (its readiness token, else its name)."""
        return self.services[name].ready.token or name


def find_cycle(graph: Mapping[str, Iterable[str]]) -> list[str] | None:
    """A dependency cycle as a path ``[a, b, ..., a]``, or ``None`` if the graph is acyclic."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for dep in graph.get(node, ()):
            if state.get(dep) == 1:
                return [*path[path.index(dep) :], dep]
            if dep not in state:
                found = visit(dep)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for node in graph:
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def start_order(stack: Stack) -> list[str]:
    """Dependencies first; otherwise the order of the file."""
    order: list[str] = []
    done: set[str] = set()

    def visit(name: str) -> None:
        if name in done:
            return
        for dep in stack.services[name].depends_on:
            visit(dep)
        done.add(name)
        order.append(name)

    for name in stack.services:
        visit(name)
    return order


def stop_order(stack: Stack) -> list[str]:
    """Dependents before their dependencies, later-started first, ``stop_last`` services as late as
    their dependents allow (so the recorder outlives everything it records but the router)."""
    started = start_order(stack)
    dependents = {name: {n for n, s in stack.services.items() if name in s.depends_on} for name in started}
    remaining = list(reversed(started))
    order: list[str] = []
    while remaining:
        stoppable = [n for n in remaining if not (dependents[n] - set(order))]
        preferred = [n for n in stoppable if not stack.services[n].stop_last] or stoppable
        chosen = preferred[0]
        order.append(chosen)
        remaining.remove(chosen)
    return order


def select(stack: Stack, only: Iterable[str] = (), without: Iterable[str] = ()) -> Stack:
    """The stack restricted to ``only`` (plus what they depend on) and without ``without``.

    A service left out by ``without`` is assumed to run elsewhere (a router on another host):
    it is dropped from the others' ``depends_on``.
    """
    only, without = list(only), list(without)
    for name in [*only, *without]:
        if name not in stack.services:
            raise StackError(f"no service named {name!r} in stack {stack.name!r}; known: {list(stack.services)}")
    keep = set(stack.services)
    if only:
        keep = set()

        def add(name: str) -> None:
            if name not in keep:
                keep.add(name)
                for dep in stack.services[name].depends_on:
                    add(dep)

        for name in only:
            add(name)
    keep -= set(without)
    keep = {n for n in keep if not keep.intersection(stack.services[n].only_without)}
    keep = {n for n in keep if set(stack.services[n].only_with) <= keep}
    if not keep:
        raise StackError("no service left to run after --only/--except")
    services = {
        name: spec.model_copy(
            update={
                "depends_on": [d for d in spec.depends_on if d in keep],
                "only_without": [d for d in spec.only_without if d in keep],
                "only_with": list(spec.only_with),
            }
        )
        for name, spec in stack.services.items()
        if name in keep
    }
    return stack.model_copy(update={"services": services})


def expand(text: str, variables: Mapping[str, str], where: str) -> str:
    """Replace ``${VAR}`` / ``${VAR:-default}``; an unset variable without default is an error."""

    def substitute(match: re.Match[str]) -> str:
        name, default = match.group(1), match.group(2)
        if name in variables:
            return variables[name]
        if default is not None:
            return default
        raise StackError(f"{where}: variable ${{{name}}} is not set and has no default (write ${{{name}:-value}})")

    return _VARIABLE.sub(substitute, text)


def _describe(error: ValidationError) -> str:
    lines = []
    for item in error.errors(include_url=False):
        location = ".".join(str(p) for p in item["loc"])
        message = item["msg"].removeprefix("Value error, ")
        lines.append(f"  {location or '<top>'}: {message}")
    return "\n".join(lines)


def parse_stack(data: object, source: str = "<stack>") -> Stack:
    """Validate already-parsed YAML/JSON data as a stack."""
    if not isinstance(data, dict):
        raise StackError(f"{source}: a stack file must be a mapping with a 'services' key, got {type(data).__name__}")
    try:
        stack = Stack.model_validate(data)
    except ValidationError as exc:
        raise StackError(f"{source} is not a valid stack file:\n{_describe(exc)}") from None
    if not stack.name:
        stack = stack.model_copy(update={"name": Path(source).stem})
    return stack


def load_stack(path: Path) -> Stack:
    """Read and validate a stack file; :class:`StackError` says what is wrong and where."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise StackError(f"cannot read stack file {path}: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise StackError(f"{path} is not valid YAML: {exc}") from None
    return parse_stack(data, str(path))
