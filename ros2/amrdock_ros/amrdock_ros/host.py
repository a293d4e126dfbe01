"""``RclpyHost``: runs the stack's nodes (:mod:`amrdock.stack.node`) as rclpy nodes.

The twin of :class:`amrdock.runtime.host.BusHost` on real ROS 2. For each hosted node it
creates one ``rclpy.node.Node`` named after ``NodeSpec.name`` (``use_sim_time`` on by
default), with

* a subscription per input port and a publisher per output port, converted with
  :mod:`amrdock_ros.convert` (latched ports are transient local, the others reliable,
  depth 10). A port whose ROS type is not installed here (``nav2_msgs/msg/SpeedLimit``
  from the wheels) is delivered *inside this process only*, between hosted nodes, and a
  warning names it;
* a timer of ``period_ns`` on the node's ROS clock (sim time from ``/clock`` when the
  host uses sim time: one ``/clock`` subscription per process, see
  :meth:`RclpyHost.ros_node`). The first tick waits until the clock has started and
  ``phase_ns`` has passed since then (rclpy timers have no phase); no tick runs at clock 0;
* parameters declared read-only from the same ROS 2 parameter file as the core
  (:mod:`amrdock_ros.params`), so ``ros2 param list`` shows what the node runs with.

A stack's TF buffer (:class:`amrdock.stack.tf.TfBuffer`: ``tf2_ros`` is not in the PyPI
wheels) is fed by the host's own ``amrdock_host`` node from ``/tf`` and ``/tf_static``
(transient local), as ``tf2_ros.TransformListener`` does; a node's own ``/tf`` output
comes back to it over DDS like anyone else's.

Everything runs on one ``SingleThreadedExecutor`` spun in the main thread (the shared
recipe's pitfall 7); ``now_ns`` given to the nodes is the ROS clock in integer ns.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import ROSClock
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node as RosNode
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time_source import TimeSource

from amrdock import messages as m
from amrdock.errors import AmrdockError
from amrdock.stack.build import Stack
from amrdock.stack.node import Node, Outputs, Port
from amrdock.stack.tf import TfBuffer
from amrdock_ros.convert import from_ros, ros_class, ros_type_name, to_ros

__all__ = ["HostedNode", "RclpyHost", "port_qos"]

STREAM_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
HOST_NODE = "amrdock_host"  # carries /clock (the time source), /tf and /tf_static


def port_qos(port: Port) -> QoSProfile:
    """The QoS of a port: transient local when latched (``/tf_static``, ``/map``), else reliable."""
    return LATCHED_QOS if port.latched else STREAM_QOS


def _same(topic: str) -> str:
    return topic


def _ros_type(msgtype: type) -> type | None:
    """The installed rclpy class of one of our dataclasses, or ``None`` when it is not installed."""
    try:
        return ros_class(ros_type_name(msgtype))
    except TypeError:
        return None


@dataclass
class HostedNode:
    """One stack node on its rclpy node: ``ros`` (the rclpy node), the stack ``node``, and
    what the host keeps about it (ticks run, messages in and out, topics kept in-process)."""

    node: Node
    ros: RosNode
    remap: Callable[[str], str]
    host: RclpyHost
    pubs: dict[str, Any] = field(default_factory=dict)
    local_only: set[str] = field(default_factory=set)
    after_tick: list[Callable[[int], None]] = field(default_factory=list)
    ticks: int = 0
    received: int = 0
    published: dict[str, int] = field(default_factory=dict)
    _first_tick_ns: int | None = None

    @property
    def name(self) -> str:
        return self.node.spec.name

    def now_ns(self) -> int:
        """The node's ROS clock (sim time under ``use_sim_time``), integer ns."""
        return int(self.ros.get_clock().now().nanoseconds)

    # ------------------------------------------------------------ inbound
    def deliver(self, topic: str, msg: object) -> None:
        """Hand one converted message of the input port ``topic`` to the node; publish its answer."""
        self.received += 1
        self.publish(self.node.on_message(topic, msg, self.now_ns()))

    def _subscriber(self, port: Port) -> Callable[[Any], None]:
        cls, topic = port.msgtype, port.topic

        def on_msg(ros_msg: Any) -> None:
            self.deliver(topic, from_ros(ros_msg, cls))

        return on_msg

    def tick(self) -> None:
        """The timer callback: :meth:`Node.on_tick` once the clock runs and the phase has passed."""
        now = self.now_ns()
        if now <= 0:
            return  # no /clock yet
        if self._first_tick_ns is None:
            self._first_tick_ns = now + self.node.spec.phase_ns
        if now < self._first_tick_ns:
            return
        self.ticks += 1
        self.publish(self.node.on_tick(now))
        for hook in self.after_tick:
            hook(now)

    # ----------------------------------------------------------- outbound
    def publish(self, out: Outputs) -> None:
        """Publish what the node returned, checked against its declared outputs."""
        spec = self.node.spec
        for topic, msg in out:
            spec.output(topic)  # raises for an undeclared output
            self.published[topic] = self.published.get(topic, 0) + 1
            if topic in self.local_only:
                self.host.deliver_local(self.remap(topic), msg)
            else:
                self.pubs[topic].publish(to_ros(msg))


class RclpyHost:
    """Hosts stack nodes as rclpy nodes on one executor (see the module docstring)."""

    def __init__(self, context: Context | None = None, *, use_sim_time: bool = True) -> None:
        self.context = context
        self.use_sim_time = use_sim_time
        self.executor = SingleThreadedExecutor(context=context)
        self.hosted: dict[str, HostedNode] = {}
        self._local_subs: dict[str, list[tuple[HostedNode, str]]] = {}
        self._ros_nodes: list[RosNode] = []
        self.time_source: TimeSource | None = None
        self.warnings: list[str] = []
        self.base = self.ros_node(HOST_NODE)

    # ------------------------------------------------------------------ nodes
    def ros_node(self, name: str, namespace: str = "", parameters: Iterable[Parameter] = ()) -> RosNode:
        """A plain rclpy node on this host's context and executor, its clock on the host's time source.

        One ``/clock`` subscription serves the whole process (rclpy gives every node with
        ``use_sim_time`` its own: with ten nodes, a thousand callbacks a second at the
        simulator's 100 Hz clock). So every node is created with ``use_sim_time`` false and
        its ROS clock attached to the host's :attr:`time_source`, which follows ``/clock``
        when the host uses sim time; ``now()`` is then the sim time in every node.
        """
        overrides = [Parameter("use_sim_time", Parameter.Type.BOOL, False), *parameters]
        node = RosNode(name, namespace=namespace or None, context=self.context, parameter_overrides=overrides)
        if self.time_source is None:
            self.time_source = TimeSource(node=node)  # the first node carries the /clock subscription
            self.time_source.ros_time_is_active = self.use_sim_time
        clock = node.get_clock()
        assert isinstance(clock, ROSClock)
        self.time_source.attach_clock(clock)
        self.executor.add_node(node)
        self._ros_nodes.append(node)
        return node

    def add(
        self,
        node: Node,
        *,
        remap: Callable[[str], str] = _same,
        namespace: str = "",
        parameters: Mapping[str, Any] | None = None,
    ) -> HostedNode:
        """Host ``node`` as the rclpy node ``<namespace>/<spec.name>``; ``remap`` maps its port
        names to ROS topics; ``parameters`` (flat ``a.b`` names) are declared read-only."""
        spec = node.spec
        key = f"{namespace}/{spec.name}" if namespace else spec.name
        if key in self.hosted:
            raise AmrdockError(f"node {key!r} is already hosted")
        ros = self.ros_node(spec.name, namespace)
        read_only = ParameterDescriptor(read_only=True)
        for pname, value in (parameters or {}).items():
            ros.declare_parameter(pname, value, read_only)
        hosted = HostedNode(node, ros, remap, self)
        for port in spec.outputs:
            cls = _ros_type(port.msgtype)
            if cls is None:
                hosted.local_only.add(port.topic)
                type_name = ros_type_name(port.msgtype)
                self._warn(
                    f"{spec.name}: {remap(port.topic)} ({type_name}) is not installed: in-process only"
                )
                continue
            hosted.pubs[port.topic] = ros.create_publisher(cls, remap(port.topic), port_qos(port))
        for port in spec.inputs:
            cls = _ros_type(port.msgtype)
            if cls is None:
                self._local_subs.setdefault(remap(port.topic), []).append((hosted, port.topic))
                continue
            ros.create_subscription(cls, remap(port.topic), hosted._subscriber(port), port_qos(port))
        if spec.period_ns is not None:
            ros.create_timer(spec.period_ns * 1e-9, hosted.tick)
        self.hosted[key] = hosted
        return hosted

    def add_stack(self, stack: Stack, parameters: Mapping[str, Mapping[str, Any]] | None = None) -> None:
        """Feed the stack's TF buffer from ROS and host its nodes in their start order
        (``parameters``: per node name, what to declare on it)."""
        for topic, static in stack.tf_sources():
            self.feed_tf(stack.tf, topic, static=static)
        for name, node in stack.nodes.items():
            self.add(
                node,
                remap=stack.remap,
                namespace=stack.namespace,
                parameters=(parameters or {}).get(name),
            )

    def feed_tf(self, buffer: TfBuffer, topic: str, *, static: bool) -> None:
        """Add every ``tf2_msgs/TFMessage`` on ``topic`` to ``buffer`` (tf2's TransformListener)."""
        cls = ros_class(ros_type_name(m.TFMessage))

        def on_tf(msg: Any) -> None:
            buffer.add_message(from_ros(msg, m.TFMessage), static=static)

        self.base.create_subscription(cls, topic, on_tf, LATCHED_QOS if static else STREAM_QOS)

    def deliver_local(self, topic: str, msg: object) -> None:
        """Deliver ``msg`` of a not-installed ROS type to the hosted nodes that read ``topic``."""
        for hosted, port_topic in self._local_subs.get(topic, []):
            hosted.deliver(port_topic, msg)

    def _warn(self, text: str) -> None:
        self.warnings.append(text)
        self.base.get_logger().warning(text)

    # --------------------------------------------------------------- running
    def spin_once(self, timeout_s: float = 0.05) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    def close(self) -> None:
        """Destroy every node this host created (the context stays with its owner)."""
        self.executor.shutdown()
        for node in self._ros_nodes:
            node.destroy_node()
        self._ros_nodes.clear()
        self.hosted.clear()
