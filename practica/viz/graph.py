"""The node/topic graph drawn like ``rqt_graph``: nodes as ellipses, topics as boxes, arrows
publisher -> topic -> subscriber, laid out left to right in layers.

Layout (a small Sugiyama scheme, enough for lab-sized graphs): the graph is made acyclic by
reversing the edges a depth-first search finds pointing back (``/cmd_vel`` -> ``/mvsim`` when a
teleop closes the loop), each vertex gets the layer of its longest incoming path, then a few
barycentre sweeps order every layer to reduce crossings. Back edges are drawn as curved arrows.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from matplotlib.axes import Axes
from matplotlib.patches import Ellipse, FancyArrowPatch, FancyBboxPatch

from practica.node.graph import GraphSnapshot

#: Topics rqt_graph hides by default ("Hide: Debug"): every ROS 2 node creates them.
DEBUG_TOPICS = ("/parameter_events", "/rosout", "/rosout_agg")

_NODE, _TOPIC = "node", "topic"


def graph_edges(graph: GraphSnapshot, *, hide_topics: Iterable[str] = DEBUG_TOPICS,
                hide_nodes: Iterable[str] = (), hide_dead_sinks: bool = False,
                hide_unconnected_topics: bool = False) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """Vertices ``[(kind, name)]`` and directed edges ``[(vertex_id, vertex_id)]`` of the picture.

    Vertex ids are ``"n:/mvsim"`` and ``"t:/odom"``. ``hide_dead_sinks`` drops topics nobody
    subscribes to (rqt_graph's "Dead sinks"), ``hide_unconnected_topics`` those with no
    publisher *or* no subscriber ("Leaf topics").
    """
    hidden_t, hidden_n = set(hide_topics), set(hide_nodes)
    vertices: list[tuple[str, str]] = []
    edges: list[tuple[str, str]] = []
    nodes = [n for n in sorted(graph.nodes) if n not in hidden_n]
    for name, info in sorted(graph.topics.items()):
        if name in hidden_t:
            continue
        pubs = [n for n in info.publishers if n not in hidden_n]
        subs = [n for n in info.subscribers if n not in hidden_n]
        if hide_dead_sinks and not subs:
            continue
        if hide_unconnected_topics and (not subs or not pubs):
            continue
        if not pubs and not subs:
            continue
        vertices.append((_TOPIC, name))
        edges += [(f"n:{p}", f"t:{name}") for p in pubs]
        edges += [(f"t:{name}", f"n:{s}") for s in subs]
    vertices = [(_NODE, n) for n in nodes] + vertices
    return vertices, edges


def layered_layout(vertex_ids: list[str], edges: list[tuple[str, str]], *, sweeps: int = 4
                   ) -> tuple[dict[str, tuple[int, float]], set[tuple[str, str]]]:
    """Layer and in-layer position of each vertex, and the set of edges drawn backwards."""
    out: dict[str, list[str]] = {v: [] for v in vertex_ids}
    for a, b in edges:
        out[a].append(b)
    # DFS from sources first (vertices without incoming edges), then from whatever is left,
    # in a stable order so the picture is the same every run.
    incoming = {v: 0 for v in vertex_ids}
    for _, b in edges:
        incoming[b] += 1
    order = sorted(vertex_ids, key=lambda v: (incoming[v] > 0, -len(out[v]), v))
    state: dict[str, int] = {}
    back: set[tuple[str, str]] = set()
    for root in order:
        if root in state:
            continue
        stack = [(root, iter(out[root]))]
        state[root] = 1
        while stack:
            v, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[v] = 2
                stack.pop()
                continue
            s = state.get(nxt, 0)
            if s == 1:
                back.add((v, nxt))
            elif s == 0:
                state[nxt] = 1
                stack.append((nxt, iter(out[nxt])))
    dag = [(a, b) for a, b in edges if (a, b) not in back]
    preds: dict[str, list[str]] = {v: [] for v in vertex_ids}
    for a, b in dag:
        preds[b].append(a)
    layer: dict[str, int] = {}

    remaining = {v: len(preds[v]) for v in vertex_ids}  # longest path, in topological order
    ready = [v for v in vertex_ids if remaining[v] == 0]
    succ: dict[str, list[str]] = {v: [] for v in vertex_ids}
    for a, b in dag:
        succ[a].append(b)
    while ready:
        v = ready.pop()
        layer[v] = max((layer[p] + 1 for p in preds[v]), default=0)
        for b in succ[v]:
            remaining[b] -= 1
            if remaining[b] == 0:
                ready.append(b)
    layers: dict[int, list[str]] = {}
    for v in vertex_ids:
        layers.setdefault(layer[v], []).append(v)
    pos = {v: float(i) for lv in layers.values() for i, v in enumerate(sorted(lv))}
    nbrs: dict[str, list[str]] = {v: [] for v in vertex_ids}
    for a, b in dag:
        nbrs[a].append(b)
        nbrs[b].append(a)
    for sweep in range(sweeps):
        keys = sorted(layers) if sweep % 2 == 0 else sorted(layers, reverse=True)
        for k in keys:
            lv = layers[k]

            def bary(v: str, lv=lv) -> float:
                ns = [pos[n] for n in nbrs[v] if layer[n] != layer[v]]
                return sum(ns) / len(ns) if ns else pos[v]

            lv.sort(key=lambda v: (bary(v), v))
            for i, v in enumerate(lv):
                pos[v] = float(i)
    # centre every layer on the tallest one
    tallest = max((len(v) for v in layers.values()), default=1)
    placed = {}
    for k, lv in layers.items():
        offset = (tallest - len(lv)) / 2.0
        for i, v in enumerate(lv):
            placed[v] = (k, offset + i)
    return placed, back


def draw_graph(ax: Axes, graph: GraphSnapshot, *, hide_topics: Iterable[str] = DEBUG_TOPICS,
               hide_nodes: Iterable[str] = (), hide_dead_sinks: bool = False,
               hide_unconnected_topics: bool = False, title: str | None = None,
               fontsize: float = 9.0) -> dict[str, tuple[float, float]]:
    """Draw ``graph`` on ``ax``; returns the centre of each vertex (ids as in :func:`graph_edges`).

    Size the figure with :func:`figure_size` so labels do not overlap.
    """
    vertices, edges = graph_edges(graph, hide_topics=hide_topics, hide_nodes=hide_nodes,
                                  hide_dead_sinks=hide_dead_sinks,
                                  hide_unconnected_topics=hide_unconnected_topics)
    ids = [("n:" if k == _NODE else "t:") + name for k, name in vertices]
    kinds = {("n:" if k == _NODE else "t:") + name: k for k, name in vertices}
    placed, back = layered_layout(ids, edges)
    dx, dy = 3.2, 0.9
    xy = {v: (layer * dx, -row * dy) for v, (layer, row) in placed.items()}
    half_w: dict[str, float] = {}
    for v, (x, y) in xy.items():
        label = v[2:]
        w = max(1.4, 0.105 * fontsize / 9.0 * len(label) + 0.5)
        half_w[v] = w / 2
        if kinds[v] == _NODE:
            ax.add_patch(Ellipse((x, y), w + 0.3, 0.62, facecolor="#dbe9f6", edgecolor="#2b5d8a", lw=1.3,
                                 zorder=3))
        else:
            ax.add_patch(FancyBboxPatch((x - w / 2, y - 0.24), w, 0.48, boxstyle="square,pad=0.02",
                                        facecolor="#fdf1d8", edgecolor="#9a6b12", lw=1.1, zorder=3))
        ax.text(x, y, label, ha="center", va="center", fontsize=fontsize, zorder=4)
    arc_top = -math.inf  # how high the back edges' arcs reach (they go over the top)
    for a, b in edges:
        (xa, ya), (xb, yb) = xy[a], xy[b]
        is_back = (a, b) in back or xb <= xa
        start = (xa + half_w[a] + (0.15 if kinds[a] == _NODE else 0), ya)
        end = (xb - half_w[b] - (0.15 if kinds[b] == _NODE else 0), yb)
        style = "arc3,rad=0.0"
        if is_back:  # over the top, from the top of the box to the top of the ellipse, head visible
            start, end = (xa, ya + 0.26), (xb, yb + 0.32)
            style = "arc3,rad=0.35"
            # a quadratic Bezier with its control point rad * chord off the chord peaks at half that
            chord = math.hypot(end[0] - start[0], end[1] - start[1])
            arc_top = max(arc_top, max(start[1], end[1]) + 0.5 * 0.35 * chord)
        ax.add_patch(FancyArrowPatch(start, end, arrowstyle="-|>", mutation_scale=14 if is_back else 12,
                                     lw=1.8 if is_back else 1.0,
                                     color="#555555" if not is_back else "#c0392b",
                                     connectionstyle=style, zorder=5 if is_back else 2, shrinkA=0,
                                     shrinkB=2))
    if xy:
        xs = [p[0] for p in xy.values()]
        ys = [p[1] for p in xy.values()]
        pad = max(half_w.values()) + 0.4
        ax.set_xlim(min(xs) - pad, max(xs) + pad)
        ax.set_ylim(min(ys) - 1.0, max(max(ys) + 0.7, arc_top + 0.15 * abs(arc_top) + 0.5))
    ax.set_aspect("auto")
    ax.axis("off")
    if title:
        ax.set_title(title)
    return xy


def figure_size(graph: GraphSnapshot, **kwargs) -> tuple[float, float]:
    """A figure size (inches) that fits the layered picture of ``graph``."""
    vertices, edges = graph_edges(graph, **kwargs)
    ids = [("n:" if k == _NODE else "t:") + name for k, name in vertices]
    placed, _ = layered_layout(ids, edges)
    layers = max((p[0] for p in placed.values()), default=0) + 1
    rows = max((p[1] for p in placed.values()), default=0) + 1
    return (max(5.0, 2.6 * layers + 1.0), max(2.5, 0.42 * rows + 1.0))


def plot_graph(graph: GraphSnapshot, *, ax: Axes | None = None, **kwargs):
    """Convenience: a new figure (or ``ax``) with the graph drawn; returns the figure."""
    import matplotlib.pyplot as plt

    draw_kwargs = {k: kwargs.pop(k) for k in ("title", "fontsize") if k in kwargs}
    if ax is None:
        fig, ax = plt.subplots(figsize=figure_size(graph, **kwargs))
    else:
        fig = ax.figure
    draw_graph(ax, graph, **kwargs, **draw_kwargs)
    return fig


__all__ = ["DEBUG_TOPICS", "draw_graph", "figure_size", "graph_edges", "layered_layout", "plot_graph"]
