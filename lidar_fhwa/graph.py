"""A launch script's nodes in one process on one executor, for fast offline replay and tests.

The nodes cannot tell: each gets the parameter files and overrides the supervisor would give
its process, and the graph stops the same way, upstream first, each node draining into the
next while the shared executor keeps serving the others.
"""

from __future__ import annotations

import importlib
import signal
import threading
from collections.abc import Mapping, Sequence

import rclpy
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from lidar_fhwa.heap import keep_freed_memory
from lidar_fhwa.launch_script import ALL_NODES, LaunchScript
from lidar_fhwa.nodes.base import ParameterValueError, StageNode, one_blas_thread


def node_cli_args(name: str, params: Sequence[object], overrides: Sequence[str]) -> list[str]:
    args = ['--ros-args', '-r', f'__node:={name}']
    for path in params:
        args += ['--params-file', str(path)]
    for item in overrides:
        args += ['-p', item]
    return args


def run_in_process(script: LaunchScript, overrides: Mapping[str, Sequence[str]]) -> int:
    """Run the graph until its source finishes or SIGINT; exit code 0 when all went well."""
    one_blas_thread()
    keep_freed_memory()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    built: dict[str, StageNode] = {}
    executor = SingleThreadedExecutor()
    try:
        # Consumers first, so their subscriptions exist before a source publishes; drained in
        # the script's (pipeline) order below.
        for spec in sorted(script.nodes, key=lambda s: s.source):
            node_class = importlib.import_module(spec.entry).NODE_CLASS
            items = list(overrides.get(ALL_NODES, ())) + list(overrides.get(spec.name, ()))
            try:
                node = node_class(cli_args=node_cli_args(spec.name, spec.params, items))
            except (ParameterValueError, ParameterException, NameValidationException) as error:
                print(f'[{spec.name}] bad parameter: {error}', flush=True)
                return 2
            built[spec.name] = node
            executor.add_node(node)
        nodes = [built[spec.name] for spec in script.nodes]
        sources = [n for n, s in zip(nodes, script.nodes, strict=True) if s.source]
        while not stop.is_set() and not (sources and all(n.finished.is_set() for n in sources)):
            executor.spin_once(timeout_sec=0.1)
        for node in nodes:
            node.drain(executor)
        return max((node.exit_code for node in nodes), default=0)
    finally:
        for node in built.values():
            node.destroy_node()
        rclpy.try_shutdown()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
