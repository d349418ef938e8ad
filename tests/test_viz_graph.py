"""rqt_graph-like drawing: layered layout, back edges for loops, hidden debug topics."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import practica  # noqa: E402
from practica.msgs import LaserScan, Twist  # noqa: E402
from practica.viz.graph import draw_graph, figure_size, graph_edges, layered_layout, plot_graph  # noqa: E402


def _graph():
    ctx = practica.connect("sim", world="mvsim_slam", seed=0)
    ctx.create_node("teleop").create_publisher(Twist, "/cmd_vel", 10)
    ctx.create_node("viewer").create_subscription(LaserScan, "/laser1", lambda m: None, 10)
    g = ctx.graph()
    ctx.shutdown()
    return g


def test_edges_go_publisher_topic_subscriber():
    vertices, edges = graph_edges(_graph())
    assert ("n:/mvsim", "t:/laser1") in edges and ("t:/laser1", "n:/viewer") in edges
    assert ("n:/teleop", "t:/cmd_vel") in edges and ("t:/cmd_vel", "n:/mvsim") in edges
    assert ("node", "/mvsim") in vertices and ("topic", "/odom") in vertices


def test_dead_sinks_can_be_hidden():
    _, edges = graph_edges(_graph(), hide_dead_sinks=True)
    assert not any(b == "t:/odom" for _, b in edges)


def test_layout_is_layered_and_breaks_cycles():
    vertices, edges = graph_edges(_graph())
    ids = [("n:" if k == "node" else "t:") + n for k, n in vertices]
    placed, back = layered_layout(ids, edges)
    layer = {v: p[0] for v, p in placed.items()}
    for a, b in edges:
        if (a, b) not in back:
            assert layer[a] < layer[b]
    assert len(back) <= 1
    assert layer["t:/laser1"] < layer["n:/viewer"]


def test_draw_returns_positions_and_figure_size_fits():
    g = _graph()
    fig, ax = plt.subplots(figsize=figure_size(g))
    xy = draw_graph(ax, g, title="t")
    assert "n:/mvsim" in xy and len(ax.patches) > len(xy)
    plt.close(fig)
    fig = plot_graph(g)
    fig.canvas.draw()
    plt.close(fig)
