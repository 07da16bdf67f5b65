"""Launch scripts: the YAML description of a node graph that the supervisor runs.

A launch script lives in ``launch_scripts/`` at the repository root::

    description: Replay a bag through the graph and record every vehicle.
    nodes:
      - name: ingest                    # ROS node name and log prefix; unique
        entry: lidar_fhwa.nodes.ingest  # module run as ``python -m entry``
        params: [config/ingest.yaml]    # parameter files, relative to the root
        source: true                    # a finite source: exit 0 winds the graph down
        stop_timeout_s: 120             # optional: seconds it may take to stop, over the
                                        # supervisor's own (a node draining slow work)
      - name: recorder
        entry: lidar_fhwa.nodes.recorder

``load_launch_script`` checks everything it can before any process starts:
unknown keys, wrong types, duplicate names and missing parameter files are
errors, never warnings. ``parse_param_overrides`` turns command-line
``node.param=value`` items into the ``name:=value`` strings that follow
``-p`` on a ROS 2 command line. ``with_workers`` runs one node as several
side by side.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "ALL_NODES",
    "LaunchScript",
    "LaunchScriptError",
    "NodeSpec",
    "load_launch_script",
    "parse_param_overrides",
    "with_workers",
]

#: Key of ``parse_param_overrides``'s result for overrides that apply to every node.
ALL_NODES = "*"

_SCRIPT_KEYS = frozenset({"description", "nodes"})
_NODE_KEYS = frozenset({"name", "entry", "params", "source", "stop_timeout_s"})
_NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_MODULE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*")
_PARAM_NAME = _MODULE  # ROS parameter names: identifiers joined by dots


class LaunchScriptError(Exception):
    """A launch script or a parameter override is invalid."""


@dataclass(frozen=True)
class NodeSpec:
    """One node of a launch script.

    ``params`` are absolute paths of ROS 2 parameter files, in the order they
    are passed (a later file overrides an earlier one). A ``source`` node is
    finite: when it exits with code 0 the input is done and the graph winds
    down. ``stop_timeout_s``, if set, replaces the supervisor's stop timeout for
    this node: one that finishes slow work in hand when stopped needs longer.
    """

    name: str
    entry: str
    params: tuple[Path, ...] = ()
    source: bool = False
    stop_timeout_s: float | None = None


@dataclass(frozen=True)
class LaunchScript:
    """A validated launch script: nodes in launch (upstream first) order."""

    path: Path
    description: str
    nodes: tuple[NodeSpec, ...]

    @property
    def names(self) -> tuple[str, ...]:
        """Node names in launch order."""
        return tuple(node.name for node in self.nodes)

    def node(self, name: str) -> NodeSpec:
        """The node called ``name``; raises LaunchScriptError if there is none."""
        for node in self.nodes:
            if node.name == name:
                return node
        msg = f"{self.path}: no node {name!r}; known nodes: {', '.join(self.names)}"
        raise LaunchScriptError(msg)

    def only(self, names: Iterable[str]) -> LaunchScript:
        """The same script restricted to ``names``, still in launch order."""
        wanted = list(names) if not isinstance(names, str) else [names]
        if not wanted:
            msg = f"{self.path}: no nodes selected; known nodes: {', '.join(self.names)}"
            raise LaunchScriptError(msg)
        unknown = [name for name in wanted if name not in self.names]
        if unknown:
            msg = (
                f"{self.path}: unknown node(s) {', '.join(map(repr, unknown))}; "
                f"known nodes: {', '.join(self.names)}"
            )
            raise LaunchScriptError(msg)
        keep = set(wanted)
        return replace(self, nodes=tuple(n for n in self.nodes if n.name in keep))


def resolve_launch_script(path_or_name: str | Path, *, root: Path) -> Path:
    """The file a launch script argument names.

    A bare name (no directory part, no suffix), like ``replay``, means
    ``root/launch_scripts/replay.yaml``; anything else is a path, relative
    to the current directory.
    """
    text = str(path_or_name)
    if not isinstance(path_or_name, Path) and "/" not in text and "." not in text:
        if not text:
            msg = f"empty launch script name {text!r}"
            raise LaunchScriptError(msg)
        return Path(root) / "launch_scripts" / f"{text}.yaml"
    return Path(path_or_name)


def load_launch_script(path_or_name: str | Path, *, root: Path) -> LaunchScript:
    """Read and validate a launch script; parameter files resolve against ``root``."""
    path = resolve_launch_script(path_or_name, root=root)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        msg = f"launch script {str(path)!r} does not exist"
        raise LaunchScriptError(msg) from exc
    except OSError as exc:
        msg = f"cannot read launch script {str(path)!r}: {exc}"
        raise LaunchScriptError(msg) from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        msg = f"{path}: invalid YAML: {exc}"
        raise LaunchScriptError(msg) from exc
    return _parse_script(data, path=path, root=Path(root))


def _parse_script(data: Any, *, path: Path, root: Path) -> LaunchScript:
    if not isinstance(data, Mapping):
        msg = f"{path}: expected a mapping with 'nodes', got {type(data).__name__} {data!r}"
        raise LaunchScriptError(msg)
    _check_keys(data, allowed=_SCRIPT_KEYS, required=frozenset({"nodes"}), where=str(path))
    description = data.get("description", "")
    if description is None:
        description = ""
    if not isinstance(description, str):
        msg = f"{path}: 'description' must be a string, got {description!r}"
        raise LaunchScriptError(msg)
    raw_nodes = data["nodes"]
    if not isinstance(raw_nodes, list) or not raw_nodes:
        msg = f"{path}: 'nodes' must be a non-empty list, got {raw_nodes!r}"
        raise LaunchScriptError(msg)
    nodes: list[NodeSpec] = []
    seen: set[str] = set()
    for index, raw in enumerate(raw_nodes):
        node = _parse_node(raw, where=f"{path}: nodes[{index}]", root=root)
        if node.name in seen:
            msg = f"{path}: nodes[{index}]: duplicate node name {node.name!r}"
            raise LaunchScriptError(msg)
        seen.add(node.name)
        nodes.append(node)
    return LaunchScript(path=path, description=description.strip(), nodes=tuple(nodes))


def _parse_node(raw: Any, *, where: str, root: Path) -> NodeSpec:
    if not isinstance(raw, Mapping):
        msg = f"{where}: expected a mapping with 'name' and 'entry', got {raw!r}"
        raise LaunchScriptError(msg)
    _check_keys(raw, allowed=_NODE_KEYS, required=frozenset({"name", "entry"}), where=where)
    name = raw["name"]
    if not isinstance(name, str) or not _NODE_NAME.fullmatch(name):
        msg = f"{where}: 'name' must be a ROS node name (letters, digits, _), got {name!r}"
        raise LaunchScriptError(msg)
    where = f"{where} ({name})"
    entry = raw["entry"]
    if not isinstance(entry, str) or not _MODULE.fullmatch(entry):
        msg = f"{where}: 'entry' must be a dotted module name, got {entry!r}"
        raise LaunchScriptError(msg)
    source = raw.get("source", False)
    if not isinstance(source, bool):
        msg = f"{where}: 'source' must be true or false, got {source!r}"
        raise LaunchScriptError(msg)
    stop_timeout_s = raw.get("stop_timeout_s")
    if stop_timeout_s is not None and (isinstance(stop_timeout_s, bool)
                                       or not isinstance(stop_timeout_s, int | float)
                                       or not stop_timeout_s > 0):
        msg = f"{where}: 'stop_timeout_s' must be a positive number, got {stop_timeout_s!r}"
        raise LaunchScriptError(msg)
    raw_params = raw.get("params", [])
    if raw_params is None:
        raw_params = []
    if not isinstance(raw_params, list):
        msg = f"{where}: 'params' must be a list of file paths, got {raw_params!r}"
        raise LaunchScriptError(msg)
    params: list[Path] = []
    for item in raw_params:
        if not isinstance(item, str) or not item:
            msg = f"{where}: 'params' entries must be file paths, got {item!r}"
            raise LaunchScriptError(msg)
        param_path = root / item
        if not param_path.is_file():
            msg = f"{where}: parameter file {item!r} does not exist (looked at {str(param_path)!r})"
            raise LaunchScriptError(msg)
        params.append(param_path.resolve())
    return NodeSpec(name=name, entry=entry, params=tuple(params), source=source,
                    stop_timeout_s=None if stop_timeout_s is None else float(stop_timeout_s))


def _check_keys(
    data: Mapping[Any, Any], *, allowed: frozenset[str], required: frozenset[str], where: str
) -> None:
    unknown = [key for key in data if key not in allowed]
    if unknown:
        msg = (
            f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; "
            f"allowed: {', '.join(sorted(allowed))}"
        )
        raise LaunchScriptError(msg)
    missing = sorted(required - set(data))
    if missing:
        msg = f"{where}: missing key(s) {', '.join(map(repr, missing))}"
        raise LaunchScriptError(msg)


def parse_param_overrides(items: Iterable[str]) -> dict[str, list[str]]:
    """Turn ``node.param=value`` items into per-node ``param:=value`` strings.

    The text before the first dot names the node; an item without a dot
    (``rate=2.0``) applies to every node and is filed under ``ALL_NODES``.
    Values are passed on untouched (ROS reads them as YAML). Items keep their
    order, so a later item for the same parameter wins.
    """
    overrides: dict[str, list[str]] = {}
    for item in items:
        if not isinstance(item, str):
            msg = f"parameter override must be a string 'node.param=value', got {item!r}"
            raise LaunchScriptError(msg)
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            msg = f"malformed parameter override {item!r}: expected 'node.param=value'"
            raise LaunchScriptError(msg)
        if not value:
            msg = f"malformed parameter override {item!r}: empty value (write '' for empty text)"
            raise LaunchScriptError(msg)
        node, dot, param = key.partition(".")
        if not dot:
            node, param = ALL_NODES, key
        elif not _NODE_NAME.fullmatch(node):
            msg = f"malformed parameter override {item!r}: bad node name {node!r}"
            raise LaunchScriptError(msg)
        if not _PARAM_NAME.fullmatch(param):
            msg = f"malformed parameter override {item!r}: bad parameter name {param!r}"
            raise LaunchScriptError(msg)
        overrides.setdefault(node, []).append(f"{param}:={value}")
    return overrides


def with_workers(script: LaunchScript, overrides: Mapping[str, Iterable[str]], name: str,
                 workers: int) -> tuple[LaunchScript, dict[str, list[str]]]:
    """``script`` with node ``name`` run as ``workers`` nodes side by side, and the overrides
    for them.

    The copies are ``name_0``, ``name_1`` ... in the node's place; each gets the overrides
    given for ``name`` and its share of the input as the parameters ``workers`` and
    ``worker_index``, which the node must split its input by (the reconstruction takes the
    tracks whose id modulo ``workers`` is its index). One worker leaves the script as it is.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        msg = f"{script.path}: workers of {name!r} must be a whole number >= 1, got {workers!r}"
        raise LaunchScriptError(msg)
    spec = script.node(name)
    result = {node: list(items) for node, items in overrides.items()}
    if workers == 1:
        return script, result
    for path in spec.params:
        # A section named for the node would reach none of its renamed copies.
        try:
            sections = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError) as exc:
            msg = f"{script.path}: cannot read parameter file {str(path)!r}: {exc}"
            raise LaunchScriptError(msg) from exc
        if isinstance(sections, Mapping) and {name, f"/{name}"} & set(sections):
            msg = (f"{script.path}: cannot run {name!r} as {workers} workers: {path} sets it "
                   f"by name; its workers need the wildcard section, /**")
            raise LaunchScriptError(msg)
    copies = [replace(spec, name=f"{name}_{k}") for k in range(workers)]
    taken = [c.name for c in copies if c.name in script.names]
    if taken:
        msg = f"{script.path}: cannot run {name!r} as {workers} workers: {taken[0]!r} is taken"
        raise LaunchScriptError(msg)
    nodes = [c for node in script.nodes for c in (copies if node.name == name else [node])]
    given = result.pop(name, [])
    for k, copy in enumerate(copies):
        result[copy.name] = [*given, f"workers:={workers}", f"worker_index:={k}"]
    return replace(script, nodes=tuple(nodes)), result
