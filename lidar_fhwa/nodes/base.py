"""What every lidar_fhwa node shares: QoS profiles, the heartbeat the supervisor watches, an
orderly stop that flushes what the node holds, and the `main()` body.

A node stops in two ways. A finite source (ingest on a bag) sets `finished` when its input is
done. Any node receives SIGINT or SIGTERM from the supervisor or a person: then `drain()` hands
on what it holds (a tracker its live tracks, the recorder its report) before the process exits,
which is why rclpy's own signal handlers are not installed (they would shut the context down
before the node could publish).
"""

from __future__ import annotations

import dataclasses
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.signals import SignalHandlerOptions
from threadpoolctl import threadpool_limits

from lidar_fhwa.heap import keep_freed_memory

# Sensor data: best effort, keep last 5 (DESIGN.md, "QoS").
SENSOR_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=5,
    reliability=qos_profile_sensor_data.reliability,
    durability=qos_profile_sensor_data.durability,
)
# Road-frame points: reliable, keep last 5. Measured here (Fast DDS, two processes on one
# host, 20 PointCloud2 at 10 Hz): a 1.3 MB VLP-32C frame sent best effort reached the other
# process 4 times in 20, reliable 20 in 20. A best-effort subscriber (RViz, a field tool)
# still matches a reliable publisher.
POINTS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=5,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)
# Per-vehicle results: reliable, transient local, deep enough that a late recorder misses none.
VEHICLE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# Every frame's objects reach the tracker: reliable and deep, since a lost frame is a missed
# detection for every vehicle in view. Transient local: the segmentation can see the tracker
# matched before the tracker has matched it, and what it sends meanwhile the tracker would
# drop; with the history it asks for them once matched. Demos that reported no vehicle at
# all: 1 in 6 before, 1 in 10 with this alone, 1 in 8 with only the segmentation's wait for
# the tracker, 0 in 10 with both.
OBJECTS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=50,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# The latest status of a stream: reliable, transient local, one deep.
STATUS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# Static transforms as tf2's static listener takes them: reliable, transient local, 100 deep
# (each static broadcaster keeps its last message for late joiners).
TF_STATIC_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

HEARTBEAT_ENV = 'LIDAR_FHWA_HEARTBEAT'

# The graph's topics (DESIGN.md, "Data flow"), named once.
POINTS_TOPIC = '/lidar_fhwa/points'
CONSUMED_TOPIC = '/lidar_fhwa/points/consumed'
STATUS_TOPIC = '/lidar_fhwa/ingest/status'
OBJECTS_TOPIC = '/lidar_fhwa/objects'
TRACKS_TOPIC = '/lidar_fhwa/tracks'
OBSERVATIONS_TOPIC = '/lidar_fhwa/observations'
MARKERS_TOPIC = '/lidar_fhwa/markers'
MODELS_TOPIC = '/lidar_fhwa/vehicles/model'
MODEL_CLOUD_TOPIC = '/lidar_fhwa/vehicles/model_cloud'
CLASSES_TOPIC = '/lidar_fhwa/vehicles/class'
CARRIAGE_TOPIC = '/lidar_fhwa/vehicles/carriage'


class ParameterValueError(ValueError):
    """A node parameter has a value the node cannot run with."""


class StageNode(Node):
    """A node of the graph: heartbeat, `finished` for finite sources, `drain()` on stop."""

    def __init__(self, name: str, **node_kwargs: object) -> None:
        # node_kwargs (cli_args, parameter_overrides) let a graph run in one process.
        super().__init__(name, **node_kwargs)  # type: ignore[arg-type]
        self.finished = threading.Event()
        self.exit_code = 0
        heartbeat = os.environ.get(HEARTBEAT_ENV)
        if heartbeat:
            beat = Path(heartbeat).touch

            def first_beat() -> None:
                # Once spinning: the subclass has made its subscriptions by then, and the
                # supervisor starts the sources only after every consumer's first beat.
                beat()
                first.cancel()

            first = self.create_timer(0.2, first_beat)
            self.create_timer(1.0, beat)

    def declare_drain_s(self, most_s: float = 10.0) -> float:
        """Declare and read ``drain_s``, how long :meth:`drain` waits for what upstream is
        still sending [s].

        Raises:
            ParameterValueError: Outside 0 .. ``most_s`` (the supervisor kills a node that
                takes 15 s to stop).

        """
        self.declare_parameter('drain_s', 1.0)
        drain_s = float(self.get_parameter('drain_s').value)
        if not 0 <= drain_s <= most_s:
            raise ParameterValueError(f'drain_s must be within 0..{most_s:g} s, got {drain_s!r}')
        return drain_s

    def drain(self, executor: SingleThreadedExecutor) -> None:
        """Hand on what the node holds before it stops; the default holds nothing."""

    def spin_for(self, executor: SingleThreadedExecutor, seconds: float) -> None:
        """Keep serving callbacks for a while (deliveries in flight during a drain)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=min(0.05, max(deadline - time.monotonic(), 0.0)))

    def spin_until_quiet(self, executor: SingleThreadedExecutor, seconds: float,
                         arrived: Callable[[], int]) -> None:
        """Keep serving callbacks until ``arrived()`` has not changed for ``seconds``: what
        upstream handed on as it stopped is still on its way."""
        seen = arrived()
        quiet_until = time.monotonic() + seconds
        while time.monotonic() < quiet_until:
            executor.spin_once(timeout_sec=0.05)
            if arrived() != seen:
                seen = arrived()
                quiet_until = time.monotonic() + seconds


def one_blas_thread() -> None:
    """Keep OpenBLAS to one thread in this process.

    The nodes' matrix products are (N, 3) by (3, 3): too small for BLAS's threads to share,
    which then spin on the core another node needs. Measured here: `inspect_carriage` took
    0.71 s of CPU a model with them and 0.44 s without, in the same wall time; the graph's
    replay of a 60 s heavy-occlusion bag 144.6 s of CPU with them, 133.0 s without.
    """
    threadpool_limits(1, user_api='blas')


def run_node(node_class: type[StageNode], args: list[str] | None = None) -> int:
    """Body of every node's `main()`: init, spin until finished or signalled, drain, exit."""
    one_blas_thread()
    keep_freed_memory()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()

    def on_signal(signum: int, _frame: object) -> None:
        if stop.is_set():  # a second signal: give up on the drain
            os._exit(128 + signum)
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node: StageNode | None = None
    try:
        try:
            node = node_class()
        except (ParameterValueError, ParameterException, NameValidationException) as error:
            # A wrong value or type (`rate:=2` where a double is declared) is the operator's
            # mistake: one clear line, and an exit code a restart will not mend.
            print(f'[{node_class.__name__}] bad parameter: {error}', file=sys.stderr)
            return 2
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and not node.finished.is_set():
            executor.spin_once(timeout_sec=0.1)
        node.drain(executor)
        return node.exit_code
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


CHECKOUT = Path(__file__).resolve().parents[2]


def shipped(relative: Path) -> Path:
    """A file shipped with lidar_fhwa: the checkout's, else the installed package's."""
    if (CHECKOUT / relative).exists():
        return CHECKOUT / relative
    from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

    return Path(get_package_share_directory('lidar_fhwa')) / relative


def declare_config(node: Node, default: Any, prefix: str = '') -> Any:  # noqa: ANN401
    """``default``'s config class filled from parameters: one per field, of the field's name
    and type, a nested config's fields under its name (``registration.fine.tolerance``).

    A field the core adds is a parameter at once, with the core's default.

    Raises:
        ConfigError: If the values are out of range (the config's own checks).

    """
    values = {}
    for item in dataclasses.fields(default):
        name, value = prefix + item.name, getattr(default, item.name)
        if dataclasses.is_dataclass(value):
            values[item.name] = declare_config(node, value, f'{name}.')
            continue
        if value is None:
            # No parameter type holds None: the parameter stays unset unless given.
            node.declare_parameter(name, None, ParameterDescriptor(dynamic_typing=True))
        else:
            # Parameters have arrays, not tuples.
            node.declare_parameter(name, list(value) if isinstance(value, tuple) else value)
        got = node.get_parameter(name).value
        values[item.name] = tuple(got) if isinstance(value, tuple) else got
    return type(default)(**values)
