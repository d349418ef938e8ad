"""The rclpy-shaped node API on the in-process bus: delivery, timers, QoS, time, graph, errors."""

import threading
import time

import pytest

import practica
from practica.msgs import LaserScan, String, Twist
from practica.node import (
    CallbackError,
    DurabilityPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from practica.node.names import InvalidNameError, resolve_topic_name


def test_message_reaches_subscriber_during_spin_not_during_publish(sim_context):
    a, b = sim_context.create_node("talker"), sim_context.create_node("listener")
    got = []
    pub = a.create_publisher(String, "chatter", 10)
    b.create_subscription(String, "chatter", got.append, 10)
    pub.publish(String(data="hi"))
    assert got == []
    assert sim_context.spin_once(0.0)
    assert [m.data for m in got] == ["hi"]


def test_timers_fire_on_simulated_time_in_creation_order(sim_context, monkeypatch):
    node = sim_context.create_node("timers")
    log = []
    node.create_timer(0.5, lambda: log.append(("a", sim_context.now())))
    node.create_timer(0.25, lambda: log.append(("b", sim_context.now())))
    waits = []  # every pacing wait of the bus would land here
    monkeypatch.setattr(sim_context.backend._cond, "wait", lambda timeout=None: waits.append(timeout))
    sim_context.spin_for(1.0)
    assert waits == []  # simulated time: no sleeping
    assert log == [("b", 0.25), ("a", 0.5), ("b", 0.5), ("b", 0.75), ("a", 1.0), ("b", 1.0)]


def test_spin_until_returns_false_on_timeout_and_true_on_predicate(sim_context):
    node = sim_context.create_node("n")
    ticks = []
    node.create_timer(0.1, lambda: ticks.append(1))
    assert sim_context.spin_until(lambda: len(ticks) >= 3, 10.0)
    assert abs(sim_context.now() - 0.3) < 1e-9
    assert not sim_context.spin_until(lambda: False, 0.5)
    assert abs(sim_context.now() - 0.8) < 1e-9


def test_keep_last_depth_drops_oldest(sim_context):
    a, b = sim_context.create_node("a"), sim_context.create_node("b")
    got = []
    pub = a.create_publisher(String, "t", 10)
    b.create_subscription(String, "t", lambda m: got.append(m.data), 2)
    for i in range(5):
        pub.publish(String(data=str(i)))
    sim_context.spin_for(0.0)
    while sim_context.spin_once(0.0):
        pass
    assert got == ["3", "4"]


def test_transient_local_late_joiner_gets_last_message(sim_context):
    a, b = sim_context.create_node("map_server"), sim_context.create_node("late")
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = a.create_publisher(String, "map", latched)
    pub.publish(String(data="old"))
    pub.publish(String(data="map"))
    got, volatile_got = [], []
    b.create_subscription(String, "map", got.append, latched)
    b.create_subscription(String, "map", volatile_got.append, 10)
    while sim_context.spin_once(0.0):
        pass
    assert [m.data for m in got] == ["map"]
    assert volatile_got == []  # a volatile subscription joining late gets nothing, as in ROS 2


def test_reliable_subscription_does_not_connect_to_best_effort_publisher(sim_context):
    a, b = sim_context.create_node("a"), sim_context.create_node("b")
    pub = a.create_publisher(LaserScan, "scan", qos_profile_sensor_data)
    strict, lenient = [], []
    b.create_subscription(LaserScan, "scan", strict.append, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    b.create_subscription(LaserScan, "scan", lenient.append, qos_profile_sensor_data)
    pub.publish(LaserScan())
    while sim_context.spin_once(0.0):
        pass
    assert strict == [] and len(lenient) == 1


def test_relative_names_resolve_against_namespace(sim_context):
    node = sim_context.create_node("driver", namespace="r1")
    pub = node.create_publisher(Twist, "cmd_vel", 10)
    assert pub.topic_name == "/r1/cmd_vel"
    assert node.get_fully_qualified_name() == "/r1/driver"
    assert resolve_topic_name("~/status", "/r1", "driver") == "/r1/driver/status"
    with pytest.raises(InvalidNameError):
        sim_context.create_node("bad-name")
    with pytest.raises(InvalidNameError):
        node.create_publisher(Twist, "cmd vel", 10)


def test_publishing_wrong_type_or_non_message_is_a_clear_error(sim_context):
    node = sim_context.create_node("n")
    pub = node.create_publisher(Twist, "cmd_vel", 10)
    with pytest.raises(TypeError, match="publishes Twist"):
        pub.publish(String(data="x"))
    with pytest.raises(TypeError, match="practica message class"):
        node.create_publisher(dict, "x", 10)


def test_graph_lists_nodes_topics_types_and_endpoints(sim_context):
    a, b = sim_context.create_node("talker"), sim_context.create_node("listener")
    a.create_publisher(Twist, "cmd_vel", 10)
    b.create_subscription(Twist, "cmd_vel", lambda m: None, 10)
    b.create_publisher(String, "status", 10)
    g = sim_context.graph()
    assert set(g.nodes) == {"/talker", "/listener"}
    assert g.topic("/cmd_vel").types == ["geometry_msgs/msg/Twist"]
    assert g.topic("cmd_vel").publishers == ["/talker"] and g.topic("cmd_vel").subscribers == ["/listener"]
    assert g.node("listener").publishers == {"/status": ["std_msgs/msg/String"]}
    assert "/cmd_vel: geometry_msgs/msg/Twist" in g.node("/listener").describe()
    assert a.get_publishers_info_by_topic("cmd_vel")[0].node_name == "talker"
    assert a.count_subscribers("/cmd_vel") == 1
    assert b.get_publisher_names_and_types_by_node("listener") == [("/status", ["std_msgs/msg/String"])]
    assert ("/cmd_vel", ["geometry_msgs/msg/Twist"]) in a.get_topic_names_and_types()


def test_destroyed_node_leaves_the_graph(sim_context):
    n = sim_context.create_node("temp")
    n.create_publisher(Twist, "x", 10)
    n.destroy_node()
    assert "/temp" not in sim_context.graph().nodes and "/x" not in sim_context.graph().topics


def test_callback_exception_is_reported_and_spinning_can_resume(sim_context):
    a, b = sim_context.create_node("a"), sim_context.create_node("b")
    pub = a.create_publisher(String, "t", 10)
    got = []

    def fragile(msg):
        if msg.data == "boom":
            raise ZeroDivisionError("student bug")
        got.append(msg.data)

    b.create_subscription(String, "t", fragile, 10)
    pub.publish(String(data="boom"))
    pub.publish(String(data="fine"))
    with pytest.raises(CallbackError, match="ZeroDivisionError: student bug") as info:
        sim_context.spin_for(0.1)
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    sim_context.spin_for(0.1)
    assert got == ["fine"]


def test_background_spinner_is_single_and_restartable(sim_context):
    node = sim_context.create_node("bg")
    ticks = []
    node.create_timer(0.01, lambda: ticks.append(sim_context.now()))
    before = threading.active_count()
    sim_context.start(realtime_factor=1.0)
    sim_context.start(realtime_factor=1.0)  # re-running the cell: still one spinner
    assert threading.active_count() == before + 1
    assert sim_context.spin_until(lambda: len(ticks) >= 5, 5.0)
    sim_context.stop()
    n = len(ticks)
    time.sleep(0.05)
    assert len(ticks) == n
    sim_context.start()
    assert sim_context.spin_until(lambda: len(ticks) >= n + 3, 5.0)
    sim_context.stop()
    assert threading.active_count() == before


def test_pacing_waits_simulated_time_over_the_realtime_factor(sim_context, monkeypatch):
    """At realtime factor K the bus waits 1/K wall second per simulated second. The wall clock is
    a fake one here that only the bus's waits advance, so the check is exact and load-free; the
    real pacing on a real clock is a figure: bench/realtime_pacing.py."""
    from practica.backends import inprocess

    wall = [100.0]
    monkeypatch.setattr(inprocess.time, "perf_counter", lambda: wall[0])
    monkeypatch.setattr(sim_context.backend._cond, "wait",
                        lambda timeout=None: wall.__setitem__(0, wall[0] + (timeout or 0.0)))
    node = sim_context.create_node("bg")
    ticks = []
    node.create_timer(0.01, lambda: ticks.append(sim_context.now()))
    sim_context.backend.realtime_factor = 2.0
    sim_context.spin_for(1.0)
    assert len(ticks) == 100
    assert wall[0] - 100.0 == pytest.approx(0.5, abs=1e-9)  # 1 simulated second at 2x


def test_publishing_from_another_thread_while_spinning_in_background(sim_context):
    a, b = sim_context.create_node("a"), sim_context.create_node("b")
    got = []
    pub = a.create_publisher(String, "t", 100)
    b.create_subscription(String, "t", got.append, 100)
    a.create_timer(0.01, lambda: None)
    sim_context.start()
    for i in range(20):
        pub.publish(String(data=str(i)))
    assert sim_context.spin_until(lambda: len(got) == 20, 2.0)
    sim_context.stop()


def test_connect_replaces_previous_default_context():
    first = practica.connect("sim")
    first.create_node("x")
    second = practica.connect("sim")
    assert not first.ok() and second.ok()
    assert first.nodes == []
    second.shutdown()


def test_unknown_backend_is_rejected_not_guessed(monkeypatch):
    with pytest.raises(ValueError, match="unknown backend 'ros3'"):
        practica.connect("ros3")
    monkeypatch.setenv("PRACTICA_BACKEND", "gazebo")
    with pytest.raises(ValueError, match="PRACTICA_BACKEND"):
        practica.connect()


def test_timer_period_must_be_positive(sim_context):
    node = sim_context.create_node("n")
    for bad in (0, -1, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            node.create_timer(bad, lambda: None)


def test_logger_prints_ros_style_with_sim_time(sim_context, capsys):
    node = sim_context.create_node("chatty")
    sim_context.spin_for(1.5)
    node.get_logger().info("hello")
    node.get_logger().warn("once only", once=True)
    node.get_logger().warn("once only", once=True)
    err = capsys.readouterr().err
    assert "[INFO] [1.500] [/chatty]: hello" in err
    assert err.count("once only") == 1


def test_a_node_nobody_keeps_a_reference_to_lives_until_shutdown(sim_context):
    import gc

    got = []
    sim_context.create_node("fire_and_forget").create_subscription(String, "t", got.append, 10)
    gc.collect()
    pub = sim_context.create_node("talker").create_publisher(String, "t", 10)
    pub.publish(String(data="still there"))
    sim_context.spin_for(0.0)
    while sim_context.spin_once(0.0):
        pass
    assert [m.data for m in got] == ["still there"]
    assert "/fire_and_forget" in sim_context.graph().nodes
