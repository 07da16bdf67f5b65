"""Tests for lidar_fhwa.launch_script: loading, validation, subsets, overrides."""

from __future__ import annotations

from pathlib import Path

import pytest

from lidar_fhwa.launch_script import (
    ALL_NODES,
    LaunchScript,
    LaunchScriptError,
    NodeSpec,
    load_launch_script,
    parse_param_overrides,
    with_workers,
)

REPLAY = """\
description: Replay a bag through the graph and record every vehicle.
nodes:
  - name: ingest                    # node name; unique
    entry: lidar_fhwa.nodes.ingest
    params: [config/ingest.yaml]
    source: true
  - name: detect
    entry: lidar_fhwa.nodes.detect
  - name: recorder
    entry: lidar_fhwa.nodes.recorder
    params: [config/recorder.yaml, config/extra.yaml]
"""


@pytest.fixture
def root(tmp_path: Path) -> Path:
    (tmp_path / "launch_scripts").mkdir()
    (tmp_path / "config").mkdir()
    for name in ("ingest", "recorder", "extra"):
        (tmp_path / "config" / f"{name}.yaml").write_text(f"{name}:\n  ros__parameters: {{}}\n")
    return tmp_path


def write(root: Path, text: str, name: str = "replay") -> Path:
    path = root / "launch_scripts" / f"{name}.yaml"
    path.write_text(text)
    return path


def test_a_bare_name_loads_from_the_launch_scripts_folder(root: Path) -> None:
    path = write(root, REPLAY)

    script = load_launch_script("replay", root=root)

    assert script.path == path
    assert script.description == "Replay a bag through the graph and record every vehicle."
    assert script.names == ("ingest", "detect", "recorder")
    assert script.nodes[0] == NodeSpec(
        name="ingest",
        entry="lidar_fhwa.nodes.ingest",
        params=((root / "config" / "ingest.yaml").resolve(),),
        source=True,
    )
    assert script.node("detect") == NodeSpec("detect", "lidar_fhwa.nodes.detect", (), False)
    assert [p.name for p in script.node("recorder").params] == ["recorder.yaml", "extra.yaml"]
    assert all(p.is_absolute() for node in script.nodes for p in node.params)


def test_a_path_loads_that_file_with_params_relative_to_the_root(
    root: Path, tmp_path: Path
) -> None:
    elsewhere = tmp_path / "elsewhere.yaml"
    elsewhere.write_text(REPLAY)

    by_str = load_launch_script(str(elsewhere), root=root)
    by_path = load_launch_script(elsewhere, root=root)

    assert by_str == by_path
    assert by_str.path == elsewhere
    assert by_str.nodes[0].params == ((root / "config" / "ingest.yaml").resolve(),)


def test_description_is_optional(root: Path) -> None:
    write(root, "nodes:\n  - {name: a, entry: pkg.a}\n")

    assert load_launch_script("replay", root=root).description == ""


def test_a_missing_launch_script_is_named_in_the_error(root: Path) -> None:
    with pytest.raises(LaunchScriptError, match=r"launch_scripts/nope\.yaml' does not exist"):
        load_launch_script("nope", root=root)


def test_a_yaml_syntax_error_is_reported(root: Path) -> None:
    write(root, "nodes:\n  - name: [unclosed\n")

    with pytest.raises(LaunchScriptError, match="invalid YAML"):
        load_launch_script("replay", root=root)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("description: only words\n", r"missing key\(s\) 'nodes'"),
        ("nodes:\n  - {entry: pkg.a}\n", r"nodes\[0\]: missing key\(s\) 'name'"),
        ("nodes:\n  - {name: a}\n", r"nodes\[0\]: missing key\(s\) 'entry'"),
    ],
)
def test_missing_keys_are_rejected(root: Path, text: str, match: str) -> None:
    write(root, text)

    with pytest.raises(LaunchScriptError, match=match):
        load_launch_script("replay", root=root)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("nodes:\n  - {name: a, entry: pkg.a, sorce: true}\n", r"unknown key\(s\) 'sorce'"),
        ("nodes: [{name: a, entry: pkg.a}]\nlaunch: x\n", r"unknown key\(s\) 'launch'"),
    ],
)
def test_unknown_keys_are_rejected_so_typos_do_not_pass(root: Path, text: str, match: str) -> None:
    write(root, text)

    with pytest.raises(LaunchScriptError, match=match):
        load_launch_script("replay", root=root)


def test_duplicate_node_names_are_rejected(root: Path) -> None:
    write(root, "nodes:\n  - {name: a, entry: pkg.a}\n  - {name: a, entry: pkg.b}\n")

    with pytest.raises(LaunchScriptError, match=r"nodes\[1\]: duplicate node name 'a'"):
        load_launch_script("replay", root=root)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("- {name: a, entry: pkg.a}\n", r"expected a mapping with 'nodes', got list"),
        ("nodes: []\n", r"'nodes' must be a non-empty list, got \[\]"),
        ("nodes: {a: 1}\n", r"'nodes' must be a non-empty list, got \{'a': 1\}"),
        ("nodes: [just-a-string]\n", r"expected a mapping .* got 'just-a-string'"),
        ("nodes: [{name: my-node, entry: pkg.a}]\n", r"'name' must be a ROS node name.*'my-node'"),
        ("nodes: [{name: 3, entry: pkg.a}]\n", r"'name' must be .* got 3"),
        (
            "nodes: [{name: a, entry: 'pkg a'}]\n",
            r"'entry' must be a dotted module name, got 'pkg a'",
        ),
        ("nodes: [{name: a, entry: pkg.a, source: 'yes'}]\n", r"'source' must be true or false"),
        ("nodes: [{name: a, entry: pkg.a, source: 1}]\n", r"'source' must be true or false, got 1"),
        (
            "nodes: [{name: a, entry: pkg.a, params: x.yaml}]\n",
            r"'params' must be a list.*'x.yaml'",
        ),
        ("nodes: [{name: a, entry: pkg.a, params: [3]}]\n", r"'params' entries must be .* got 3"),
        ("description: [1]\nnodes: [{name: a, entry: pkg.a}]\n", r"'description' must be a str"),
        (
            "nodes: [{name: a, entry: pkg.a, stop_timeout_s: 0}]\n",
            r"\(a\): 'stop_timeout_s' must be a positive number, got 0",
        ),
        (
            "nodes: [{name: a, entry: pkg.a, stop_timeout_s: true}]\n",
            r"'stop_timeout_s' must be a positive number, got True",
        ),
        (
            "nodes: [{name: a, entry: pkg.a, stop_timeout_s: soon}]\n",
            r"'stop_timeout_s' must be a positive number, got 'soon'",
        ),
    ],
)
def test_wrong_types_are_rejected_showing_the_value(root: Path, text: str, match: str) -> None:
    write(root, text)

    with pytest.raises(LaunchScriptError, match=match):
        load_launch_script("replay", root=root)


def test_a_parameter_file_that_does_not_exist_is_rejected(root: Path) -> None:
    write(root, "nodes: [{name: a, entry: pkg.a, params: [config/missing.yaml]}]\n")

    with pytest.raises(LaunchScriptError, match=r"\(a\): parameter file 'config/missing.yaml'"):
        load_launch_script("replay", root=root)


def test_only_keeps_the_selected_nodes_in_launch_order(root: Path) -> None:
    write(root, REPLAY)
    script = load_launch_script("replay", root=root)

    subset = script.only(["recorder", "ingest"])

    assert isinstance(subset, LaunchScript)
    assert subset.names == ("ingest", "recorder")
    assert subset.path == script.path
    assert subset.description == script.description
    assert script.only("detect").names == ("detect",)


def test_only_names_unknown_nodes_and_lists_the_known_ones(root: Path) -> None:
    write(root, REPLAY)
    script = load_launch_script("replay", root=root)

    with pytest.raises(
        LaunchScriptError,
        match=r"unknown node\(s\) 'detetc'; known nodes: ingest, detect, recorder",
    ):
        script.only(["ingest", "detetc"])
    with pytest.raises(LaunchScriptError, match="no nodes selected"):
        script.only([])


def test_node_lookup_of_an_unknown_name_raises(root: Path) -> None:
    write(root, REPLAY)

    with pytest.raises(LaunchScriptError, match="no node 'x'; known nodes: ingest"):
        load_launch_script("replay", root=root).node("x")


def test_param_overrides_are_grouped_by_node_as_ros_assignments() -> None:
    overrides = parse_param_overrides(
        ["ingest.source=/x.mcap", "recorder.report=out.json", "rate=2.0", "ingest.qos.depth=5"]
    )

    assert overrides == {
        "ingest": ["source:=/x.mcap", "qos.depth:=5"],
        "recorder": ["report:=out.json"],
        ALL_NODES: ["rate:=2.0"],
    }


def test_param_override_values_keep_equals_signs_and_order() -> None:
    overrides = parse_param_overrides(["a.expr=x=1", "a.expr=y"])

    assert overrides == {"a": ["expr:=x=1", "expr:=y"]}


@pytest.mark.parametrize(
    ("item", "match"),
    [
        ("ingest.source", r"malformed parameter override 'ingest.source': expected"),
        ("=2.0", r"malformed parameter override '=2.0'"),
        ("ingest.source=", r"'ingest.source=': empty value"),
        (".source=1", r"bad node name ''"),
        ("my-node.x=1", r"bad node name 'my-node'"),
        ("ingest.=1", r"bad parameter name ''"),
        ("ingest.a b=1", r"bad parameter name 'a b'"),
        ("ingest.a..b=1", r"bad parameter name 'a..b'"),
    ],
)
def test_malformed_param_overrides_are_rejected(item: str, match: str) -> None:
    with pytest.raises(LaunchScriptError, match=match):
        parse_param_overrides([item])


def test_a_node_run_as_workers_becomes_copies_in_its_place_each_with_its_share(
        root: Path) -> None:
    write(root, REPLAY)
    script = load_launch_script("replay", root=root)
    overrides = parse_param_overrides(["detect.voxel=0.1", "recorder.report=r.json", "rate=2"])

    parallel, given = with_workers(script, overrides, "detect", 3)

    assert parallel.names == ("ingest", "detect_0", "detect_1", "detect_2", "recorder")
    assert {parallel.node(f"detect_{k}").entry for k in range(3)} == {"lidar_fhwa.nodes.detect"}
    assert given == {
        "recorder": ["report:=r.json"],
        ALL_NODES: ["rate:=2"],
        **{f"detect_{k}": ["voxel:=0.1", "workers:=3", f"worker_index:={k}"] for k in range(3)},
    }
    # One host can run some of the workers.
    assert parallel.only(["detect_1"]).names == ("detect_1",)
    assert with_workers(script, overrides, "detect", 1) == (script, overrides)


@pytest.mark.parametrize(
    ("name", "workers", "match"),
    [
        ("detect", 0, r"workers of 'detect' must be a whole number >= 1, got 0"),
        ("detect", 1.5, r"got 1.5"),
        ("detect", True, r"got True"),
        ("detetc", 2, r"no node 'detetc'; known nodes: ingest, detect, recorder"),
    ],
)
def test_bad_workers_are_refused_by_name(root: Path, name: str, workers: object,
                                         match: str) -> None:
    write(root, REPLAY)
    script = load_launch_script("replay", root=root)

    with pytest.raises(LaunchScriptError, match=match):
        with_workers(script, {}, name, workers)  # type: ignore[arg-type]


def test_workers_whose_names_are_taken_are_refused(root: Path) -> None:
    write(root, REPLAY.replace("name: recorder", "name: detect_1"))
    script = load_launch_script("replay", root=root)

    with pytest.raises(LaunchScriptError, match=r"as 2 workers: 'detect_1' is taken"):
        with_workers(script, {}, "detect", 2)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        # A section named for the node would reach none of its renamed copies.
        ("detect:\n  ros__parameters: {voxel: 0.1}\n",
         r"detect.yaml sets it by name; its workers need"),
        ("detect: [unclosed\n", r"cannot read parameter file .*detect.yaml"),
    ],
    ids=["set-by-name", "broken"],
)
def test_workers_of_a_node_whose_parameter_file_they_cannot_share_are_refused(
        root: Path, text: str, match: str) -> None:
    (root / "config" / "detect.yaml").write_text(text)
    write(root, REPLAY.replace("entry: lidar_fhwa.nodes.detect",
                               "entry: lidar_fhwa.nodes.detect\n    params: [config/detect.yaml]"))
    script = load_launch_script("replay", root=root)

    with pytest.raises(LaunchScriptError, match=match):
        with_workers(script, {}, "detect", 2)
