"""Fixtures shared by the tests that run the graph: a bag of a flat road seen from 2 m up, and
the environment a child process of the graph gets."""

from __future__ import annotations

import itertools
import os
import random
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / 'test' / 'fixtures'
START_NS = 1_780_000_000_000_000_000
# Counted from a random start: CI jobs side by side on one host have the same small pids.
_RUNS = itertools.count(random.SystemRandom().randrange(100))


def ground_frame_points(rng: np.random.Generator, count: int = 20_000) -> np.ndarray:
    """A flat ground 2 m below a level sensor, in the sensor frame, with 2 cm of noise."""
    from lidar_fhwa.io import POINT_DTYPE

    points = np.zeros(count, dtype=POINT_DTYPE)
    radius = rng.uniform(3.0, 40.0, count)
    azimuth = rng.uniform(-np.pi, np.pi, count)
    points['x'], points['y'] = radius * np.cos(azimuth), radius * np.sin(azimuth)
    points['z'] = -2.0 + rng.normal(0.0, 0.02, count)
    points['intensity'] = rng.uniform(0, 100, count)
    points['ring'] = rng.integers(0, 32, count)
    points['time'] = ((azimuth + np.pi) / (2 * np.pi) * 0.1).astype(np.float32)
    return points


def write_ground_bag(path: Path, frames: int, *, storage: str = 'mcap') -> Path:
    from lidar_fhwa.io import Frame, write_point_bag

    rng = np.random.default_rng(7)
    write_point_bag(path, (Frame(START_NS + i * 100_000_000, ground_frame_points(rng), 'velodyne')
                           for i in range(frames)), storage=storage)
    return path


@pytest.fixture
def ground_bag(tmp_path: Path) -> Path:
    """30 frames at 10 Hz of a flat road."""
    return write_ground_bag(tmp_path / 'ground_bag', 30)


@pytest.fixture
def make_ground_bag() -> Callable[..., Path]:
    """`make_ground_bag(path, frames, storage=...)`: a bag of a flat road."""
    return write_ground_bag


GRAPH_FIXTURES = {'run_cli', 'graph_env', 'demo_run'}
"""Fixtures of the tests that start processes of the graph (or the CLI, which may)."""
GRAPH_FILES = ('test/nodes/', 'test/test_supervisor.py')


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Groups for pytest-xdist (`./lidar-fhwa test` runs a worker a core, ``--dist
    loadgroup``): the tests that start processes of the graph run on one worker, one at a
    time as they would alone, on one DDS domain; the others go to a worker a file at a
    time, so that a file's cached simulations are built once."""
    for item in items:
        path = item.nodeid.split('::')[0]
        graph = bool(GRAPH_FIXTURES & set(getattr(item, 'fixturenames', ()))) or path.startswith(
            GRAPH_FILES)
        item.add_marker(pytest.mark.xdist_group('graph' if graph else path))


def _graph_env() -> dict[str, str]:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT), str(FIXTURES), env.get('PYTHONPATH', '')])
    return env


def _run_cli(args: tuple[str, ...], graph_env: dict[str, str],
             timeout: float) -> subprocess.CompletedProcess[str]:
    # A DDS domain of its own per run: a graph still shutting down from the test before (its
    # transient-local status, its last frames) must not reach this one.
    env = dict(graph_env, ROS_DOMAIN_ID=str(1 + next(_RUNS) % 100))
    return subprocess.run([sys.executable, '-m', 'lidar_fhwa.cli', *args], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def graph_env() -> dict[str, str]:
    """The environment of `./lidar-fhwa`, plus the test fixture nodes on PYTHONPATH."""
    return _graph_env()


@pytest.fixture
def run_cli(graph_env: dict[str, str]) -> Callable[..., subprocess.CompletedProcess[str]]:
    """Run `lidar-fhwa ARGS...` in the prepared environment and capture its output."""

    def run(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
        return _run_cli(args, graph_env, timeout)

    return run


@dataclass(frozen=True)
class DemoRun:
    """One `./lidar-fhwa demo --report REPORT`: its output and its report's path (the models
    beside it, in ``REPORT.models``)."""

    done: subprocess.CompletedProcess[str]
    report: Path


@pytest.fixture(scope='session')
def demo_run(tmp_path_factory: pytest.TempPathFactory) -> DemoRun:
    """The demo, run once for the tests that read what it printed and wrote: each run of its
    graph takes half a minute. The tests leave its files as they are."""
    report = tmp_path_factory.mktemp('demo') / 'demo.json'
    return DemoRun(_run_cli(('demo', '--report', str(report)), _graph_env(), 120.0), report)
