"""RViz's "2D Goal Pose" for notebooks: click on the map to set (and publish) a navigation goal.

:class:`GoalPicker` shows the world as an image; a click becomes a goal in the world ("map")
frame. With a node it publishes a ``geometry_msgs/PoseStamped`` on ``goal_pose`` exactly as RViz
does (``header.frame_id = "map"``); without one it only records the goal for the next run.

Clicks need ``ipyevents`` (in the ``lab`` extra). Without it the same widget offers x/y boxes and
a button, and :meth:`GoalPicker.set_goal` sets a goal by code, so a notebook runs unattended the
same way it runs interactively. The figure has the map's aspect ratio and is shown at its own pixel
size (never stretched). Under the widget a small plain image (a :class:`~practica.viz.display.Picture`)
records the map with the latest goal: it is what the saved notebook and its HTML export show, and
the only output when nobody watches (nbval, CI). A click is published at once, so a controller
running in the background (``ctx.start()``) turns to the new goal while it drives;
:meth:`GoalPicker.attach` points the picker at another node (a new run's context).
"""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from practica.sim.spec import WorldSpec

from .display import Picture, is_live
from .mapview import draw_world, world_bounds

#: width of the map figure (inches at ``dpi``); the height follows the map's aspect ratio
MAP_WIDTH_IN = 6.4
#: displayed width (px) of the saved-notebook record under a live widget
RECORD_WIDTH_PX = 320


def map_figsize(world: WorldSpec, width: float = MAP_WIDTH_IN) -> tuple[float, float]:
    """A figure size (inches) with the map's aspect ratio (height clamped to 0.3-1.6 x width),
    plus room for the title and axis labels."""
    b = world_bounds(world)
    if b is None:
        return (width, width * 0.75)
    aspect = (b[3] - b[2]) / max(b[1] - b[0], 1e-9)
    return (width, width * min(max(aspect, 0.3), 1.6) + 0.7)


def pixel_to_world(px: float, py: float, *, shown_width: float, shown_height: float, fig: Figure,
                   ax: Any) -> tuple[float, float]:
    """World (x, y) under a click at pixel (px, py) of an image shown ``shown_width`` pixels wide.

    Browsers may scale the image, so the click is first brought back to the figure's own pixels;
    image rows grow downwards while matplotlib's display coordinates grow upwards.
    """
    width, height = fig.canvas.get_width_height()
    sx = width / shown_width if shown_width else 1.0
    sy = height / shown_height if shown_height else 1.0
    disp = (px * sx, height - py * sy)
    x, y = ax.transData.inverted().transform(disp)
    return float(x), float(y)


class GoalPicker:
    """Click on the map to set a goal; ``picker.goal`` is the latest one, ``picker.goals`` all.

    Args:
        world: what to draw (a WorldSpec, e.g. ``ctx.sim.world``).
        node: optional practica node; each goal is then published on ``topic`` in ``frame``.
        on_goal: optional callback ``on_goal(x, y)``.
        start: optional robot position to mark on the map.
    """

    def __init__(self, world: WorldSpec, *, node: Any = None, topic: str = "goal_pose", frame: str = "map",
                 on_goal: Callable[[float, float], None] | None = None,
                 figsize: tuple[float, float] | None = None, dpi: int = 100,
                 start: Sequence[float] | None = None):
        self.world = world
        self.frame = frame
        self.topic = topic
        self.on_goal = on_goal
        self.goal: tuple[float, float] | None = None
        self.goals: list[tuple[float, float]] = []
        self._pub = None
        self._node = None
        if node is not None:
            self.attach(node)
        self.fig = Figure(figsize=figsize or map_figsize(world), dpi=dpi, layout="constrained")
        FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_subplot(1, 1, 1)
        draw_world(self.ax, world, vehicles=True)
        if start is not None:
            self.ax.plot([start[0]], [start[1]], "o", color="tab:green", zorder=6)
        (self._marker,) = self.ax.plot([], [], "*", color="gold", markersize=16, markeredgecolor="k", zorder=7)
        self.ax.set_title("click to set the goal (2D Goal Pose)")
        self._widget = None
        self._image = None
        self._status = None
        self.picture = Picture()
        self.has_clicks = False

    def attach(self, node: Any) -> None:
        """Publish goals from now on through ``node`` (e.g. a node of a context driving a
        controller in the background): the next click reaches that controller at once."""
        from practica.msgs import PoseStamped

        self._node = node
        self._pub = node.create_publisher(PoseStamped, self.topic, 1)

    # --- goals --------------------------------------------------------------------------------
    def set_goal(self, x: float, y: float) -> tuple[float, float]:
        """Set (and publish, with a node) a goal at (x, y) in the map frame, as a click would."""
        goal = (float(x), float(y))
        self.goal = goal
        self.goals.append(goal)
        self._marker.set_data([goal[0]], [goal[1]])
        if self._pub is not None:
            from practica.msgs import PoseStamped

            msg = PoseStamped()
            msg.header.frame_id = self.frame
            msg.header.stamp = self._node.get_clock().now().to_msg()
            msg.pose.position.x, msg.pose.position.y = goal
            self._pub.publish(msg)
        if self.on_goal is not None:
            self.on_goal(*goal)
        self._refresh()
        return goal

    def _on_click(self, event: dict[str, Any]) -> None:
        x, y = pixel_to_world(event.get("relativeX", 0.0), event.get("relativeY", 0.0),
                              shown_width=event.get("boundingRectWidth", 0.0),
                              shown_height=event.get("boundingRectHeight", 0.0), fig=self.fig, ax=self.ax)
        self.set_goal(x, y)

    # --- the widget -----------------------------------------------------------------------------
    def png(self) -> bytes:
        buf = io.BytesIO()
        self.fig.savefig(buf, format="png")
        return buf.getvalue()

    def size_px(self) -> tuple[int, int]:
        """The figure's own size in pixels (the widget shows it at exactly this size)."""
        w, h = self.fig.canvas.get_width_height()
        return int(w), int(h)

    def _refresh(self) -> None:
        png = self.png()
        if self._image is not None:
            self._image.value = png
        self.picture.update(png)
        if self._status is not None and self.goal is not None:
            self._status.value = f"goal: ({self.goal[0]:.2f}, {self.goal[1]:.2f}) in '{self.frame}'"

    @property
    def widget(self):
        """The ipywidgets box: the map (clickable with ipyevents) plus x/y boxes and a button."""
        if self._widget is not None:
            return self._widget
        import ipywidgets as w

        width, height = self.size_px()
        self._image = w.Image(value=self.png(), format="png",
                              layout=w.Layout(width=f"{width}px", height=f"{height}px",
                                              object_fit="contain"))
        self._image.add_class("practica-goal-map")
        try:
            from ipyevents import Event

            self._events = Event(source=self._image, watched_events=["click"])
            self._events.on_dom_event(self._on_click)
            self.has_clicks = True
        except ImportError:
            self.has_clicks = False
        gx = w.FloatText(description="x [m]", layout=w.Layout(width="160px"))
        gy = w.FloatText(description="y [m]", layout=w.Layout(width="160px"))
        send = w.Button(description="Send goal", icon="flag")
        send.on_click(lambda _b: self.set_goal(gx.value, gy.value))
        hint = "click on the map, or type x, y" if self.has_clicks else "type x, y (pip install ipyevents for clicks)"
        self._status = w.Label(value=hint)
        self._widget = w.VBox([self._image, w.HBox([gx, gy, send]), self._status])
        return self._widget

    def show(self, *, live: bool | None = None) -> None:
        """The clickable widget plus a small record image when someone watches; else the map."""
        from IPython.display import display

        live = is_live() if live is None else live
        if live:
            display(self.widget)
            self.picture.width = RECORD_WIDTH_PX
        self.picture.show(self.png())

    def _ipython_display_(self) -> None:
        self.show()


__all__ = ["GoalPicker", "pixel_to_world"]
