"""Where a view's pictures go, and how fast a run plays for a person watching it.

Three pieces shared by every live view (:class:`~practica.viz.live.LiveView`, the teleop panel,
the goal picker, :class:`~practica.viz.forces.ForceView`):

- :func:`display_mode` says who is watching. ``"live"``: an IPython kernel with a person behind
  it (JupyterLab, Notebook, VS Code): views animate and runs are paced. ``"headless"``: a kernel
  nobody watches (nbval, ``nbconvert --execute``/nbclient under pytest or CI): views render their
  final frame only and runs go as fast as the CPU allows. ``"script"``: no kernel at all.
  How it is decided, first match wins:

  1. no IPython kernel -> ``"script"``;
  2. ``PRACTICA_LIVE=0`` (or false/no/off) -> ``"headless"``; ``PRACTICA_LIVE=1`` -> ``"live"``;
  3. ``CI`` or ``PYTEST_CURRENT_TEST`` in the kernel's environment -> ``"headless"``
     (pytest sets the latter while nbval starts the notebook's kernel, which inherits it; CI
     services set ``CI``);
  4. otherwise ``"live"``.

  A kernel cannot see whether a browser renders its output, so batch runs outside pytest/CI
  (``jupyter nbconvert --execute``, papermill) should set ``PRACTICA_LIVE=0``, or they play in real
  time (correct, only slower).

- :class:`Picture` is a plain ``image/png`` output updated in place through a display id. It is
  what a saved notebook, ``nbconvert --to html`` and GitHub show. A widget is never the only
  copy of a picture (a widget's view is gone after save and reopen, "model not found"): while
  someone watches, a live view plays its frames in an ``ipywidgets.Image`` laid out in one row
  with the controls it goes with, and its :class:`Picture`, right after, is hidden meanwhile
  (:data:`WIDGET_CSS`), kept in step once a second and given the last frame.

- :class:`Pacer` keeps simulated time in step with the wall clock at a chosen speed (1x, 2x, 5x or
  as fast as possible) and says when the next display frame is due (>= 10 frames/s). The clock is
  injectable, so the pacing is tested on simulated clocks.
"""

from __future__ import annotations

import io
import math
import os
import threading
import time
from collections.abc import Callable
from typing import Any

#: the speed choices offered to a student: multiples of real time; 0.0 = as fast as possible
SPEEDS: dict[str, float] = {"1x": 1.0, "2x": 2.0, "5x": 5.0, "max": 0.0}
#: display frames per wall-clock second while a run plays
FRAME_RATE_HZ = 10.0
#: a run that falls this far behind the wall clock (s) is re-anchored instead of rushing to catch up
MAX_LAG_S = 0.25

_FALSE = ("0", "false", "no", "off")
_TRUE = ("1", "true", "yes", "on")
_speed_lock = threading.Lock()
_speed: float | None = None  # None: PRACTICA_SPEED or 1x


def in_kernel() -> bool:
    """True inside an IPython kernel (a notebook), False in a plain interpreter or terminal IPython."""
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    shell = get_ipython()
    return shell is not None and getattr(shell, "kernel", None) is not None


def display_mode() -> str:
    """``"live"``, ``"headless"`` or ``"script"``: see the module docstring for the rules."""
    if not in_kernel():
        return "script"
    flag = os.environ.get("PRACTICA_LIVE", "").strip().lower()
    if flag in _FALSE:
        return "headless"
    if flag in _TRUE:
        return "live"
    if os.environ.get("CI") or os.environ.get("PYTEST_CURRENT_TEST"):
        return "headless"
    return "live"


def is_live() -> bool:
    """True when a person watches (views animate, runs are paced, widgets are shown)."""
    if display_mode() != "live":
        return False
    try:
        import ipywidgets  # noqa: F401
    except ImportError:
        return False
    return True


def parse_speed(speed: str | float | None) -> float:
    """``"1x"``, ``"2x"``, ``"5x"``, ``"max"`` (or a number: times real time; 0 = max) -> factor."""
    if speed is None:
        return current_speed()
    if isinstance(speed, str):
        key = speed.strip().lower()
        if key in SPEEDS:
            return SPEEDS[key]
        if key in ("fast", "fastest", "inf", "unpaced"):
            return 0.0
        try:
            value = float(key.rstrip("x"))
        except ValueError:
            raise ValueError(f"unknown speed {speed!r}: one of {', '.join(SPEEDS)} or a number") from None
    else:
        value = float(speed)
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"speed must be a finite multiple of real time >= 0 (0 = max), got {speed!r}")
    return value


def current_speed() -> float:
    """The kernel-wide default speed (``set_speed``, else ``PRACTICA_SPEED``, else 1x)."""
    with _speed_lock:
        if _speed is not None:
            return _speed
    return parse_speed(os.environ.get("PRACTICA_SPEED", "1x"))


def set_speed(speed: str | float) -> float:
    """Set the default speed of the runs that live views show from now on; returns the factor."""
    global _speed
    value = parse_speed(speed)
    with _speed_lock:
        _speed = value
    return value


def playback_speed(speed: str | float | None = None) -> float:
    """The factor a run should be paced at now: 0.0 (unpaced) unless someone watches."""
    return parse_speed(speed) if is_live() else 0.0


def speed_label(factor: float) -> str:
    for name, value in SPEEDS.items():
        if value == factor:
            return name
    return f"{factor:g}x"


class Pacer:
    """Plays simulated time at ``speed`` x the wall clock and times the display frames.

    ``wait(sim_t)`` sleeps until the wall clock has caught up with simulated time ``sim_t`` (s);
    ``frame_due()`` is True at most ``fps`` times per wall second (and on the first call). With
    ``speed == 0`` nothing waits. ``clock``/``sleep`` default to ``time.monotonic``/``time.sleep``;
    tests pass a simulated clock.
    """

    def __init__(self, speed: str | float = 1.0, *, fps: float = FRAME_RATE_HZ,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], Any] = time.sleep):
        self._clock, self._sleep = clock, sleep
        self.fps = float(fps)
        self._speed = parse_speed(speed)
        self._anchor: tuple[float, float] | None = None  # (wall s, sim s)
        self._last_frame = -math.inf
        self.frames = 0
        self.waited_s = 0.0

    @property
    def speed(self) -> float:
        return self._speed

    @speed.setter
    def speed(self, value: str | float) -> None:
        self._speed = parse_speed(value)
        self._anchor = None  # a new speed starts from here, without jumps

    def wait(self, sim_t: float) -> float:
        """Sleep until the wall clock matches ``sim_t``; returns the seconds slept."""
        if self._speed <= 0:
            return 0.0
        now = self._clock()
        if self._anchor is None:
            self._anchor = (now, sim_t)
            return 0.0
        wall0, sim0 = self._anchor
        delay = wall0 + (sim_t - sim0) / self._speed - now
        if delay < -MAX_LAG_S:  # rendering or the controller is slower than real time: re-anchor
            self._anchor = (now, sim_t)
            return 0.0
        if delay > 0:
            self._sleep(delay)
            self.waited_s += delay
            return delay
        return 0.0

    def frame_due(self) -> bool:
        """True when a display frame should be rendered now (counts it)."""
        now = self._clock()
        if now - self._last_frame >= 1.0 / self.fps - 1e-9:
            self._last_frame = now
            self.frames += 1
            return True
        return False


class Picture:
    """One plain ``image/png`` output, replaced in place (a display id), that outlives the kernel.

    ``show(png)`` displays it (once); ``update(png)`` replaces the image (from any thread, also
    after the cell finished). ``width`` (px) fixes the displayed width, e.g. a thumbnail.
    """

    def __init__(self, *, width: int | None = None):
        self.width = width
        self._handle = None
        self._lock = threading.Lock()
        self.updates = 0
        self.last_png: bytes | None = None

    @property
    def shown(self) -> bool:
        return self._handle is not None

    def _image(self, png: bytes):
        from IPython.display import Image

        return Image(data=png, format="png", width=self.width)

    def show(self, png: bytes) -> None:
        from IPython.display import display

        with self._lock:
            self.last_png = png
            if self._handle is None:
                self._handle = display(self._image(png), display_id=True)
            else:
                self._handle.update(self._image(png))

    def update(self, png: bytes) -> None:
        """Replace the displayed image (does nothing before ``show``)."""
        with self._lock:
            self.last_png = png
            if self._handle is None:
                return
            self._handle.update(self._image(png))
            self.updates += 1


#: how often (wall s) a watched run's plain record (the saved notebook's copy) follows its live picture
RECORD_PERIOD_S = 1.0


class LivePicture:
    """A watched run's picture: frames in an ``ipywidgets.Image``, then its plain :class:`Picture`.

    The widget (class ``practica-live-view``) plays every frame and carries a hidden note with the
    latest simulated time, "interrupted at t = ... s: the kernel was restarted or shut down",
    which the page shows by itself once JupyterLab cuts the widget off its kernel
    (:data:`WIDGET_CSS`). The plain picture right after it, hidden while the widget shows, follows
    once a second and takes the last frame: it is what the saved notebook keeps. :meth:`retire`
    gives the place to that picture when the run is over. ``show(png, beside=widget)`` lays
    another widget (a teleop panel, a goal picker) out left of the frames, in one row: one widget
    lays both out, so they sit side by side (JupyterLab stacks separate outputs, each as wide as
    the cell); such a row stays when the run is over, for the part beside it is still in use.
    """

    def __init__(self) -> None:
        self.record = Picture()
        self._box = None
        self._beside = False
        self._image = None
        self._note = None
        self._note_text = ""
        self._handle = None
        self._record_at = -math.inf
        self._lock = threading.Lock()

    def widget(self, png: bytes):
        """The frames' widget (built once, at ``png``'s own size): the image and the hidden note."""
        if self._box is None:
            import ipywidgets as w
            from PIL import Image as PILImage

            with PILImage.open(io.BytesIO(png)) as im:
                width, height = im.size
            self._image = w.Image(value=png, format="png",
                                  layout=w.Layout(width=f"{width}px", height=f"{height}px"))
            self._image.add_class("practica-live-image")
            self._note = w.HTML()
            self._note.add_class("practica-restart-note")
            self.note(self._note_text)
            self._box = w.VBox([self._image, self._note, widget_css()], layout=w.Layout(width="fit-content"))
            self._box.add_class("practica-live-view")
        return self._box

    def show(self, png: bytes, *, beside: Any = None) -> Any:
        """Display the frames' widget (``beside`` left of it), then the plain picture; returns
        the widget's display handle."""
        import ipywidgets as w
        from IPython.display import display

        row = self.widget(png)
        if beside is not None:
            row = w.HBox([beside, row], layout=w.Layout(align_items="flex-start"))
            row.add_class("practica-live-row")
        self._beside = beside is not None
        self._handle = display(row, display_id=True)
        self.record.show(png)
        return self._handle

    @property
    def handle(self) -> Any:
        """The display handle of the widget (or row), None when not shown or retired."""
        return self._handle

    def note(self, text: str) -> None:
        """What the page shows if the kernel goes away from now on ("" for nothing)."""
        import html

        self._note_text = text
        if self._note is not None:
            value = f"<div class='practica-when-gone'>{html.escape(text)}</div>" if text else ""
            if self._note.value != value:
                self._note.value = value

    def update(self, png: bytes, *, t: float | None = None, final: bool = False) -> None:
        """A new frame (at simulated time ``t``, s): in the widget now, in the record once a
        second and when ``final``."""
        with self._lock:
            if self._image is not None and self._handle is not None:
                self._image.value = png
                if t is not None and math.isfinite(t) and not final:
                    self.note(f"interrupted at t = {t:.1f} s: the kernel was restarted or shut down")
                now = time.monotonic()
                if not (final or now - self._record_at >= RECORD_PERIOD_S):
                    return
                self._record_at = now
            self.record.update(png)

    def retire(self) -> None:
        """The run is over: the widget gives way to the plain picture (the same last frame); a
        row with a part beside stays."""
        from IPython.display import HTML

        if self._beside:
            return
        handle, self._handle = self._handle, None
        if handle is not None:
            handle.update(HTML(""))


def png_bytes(image: Any) -> bytes:
    """PNG bytes of a PIL image (or pass PNG bytes through)."""
    if isinstance(image, bytes | bytearray):
        return bytes(image)
    buf = io.BytesIO()
    image.save(buf, format="PNG", compress_level=1)
    return buf.getvalue()


def speed_widget(on_change: Callable[[float], None] | None = None, *, value: float | None = None):
    """Toggle buttons 1x / 2x / 5x / max that set :func:`set_speed` (and call ``on_change``)."""
    import ipywidgets as w

    factor = current_speed() if value is None else value
    buttons = w.ToggleButtons(options=list(SPEEDS), value=speed_label(factor) if speed_label(factor) in SPEEDS else "1x",
                              description="speed", tooltips=["real time", "2 x real time", "5 x real time",
                                                             "as fast as possible"],
                              style={"button_width": "56px", "description_width": "initial"})
    buttons.add_class("practica-speed")

    def changed(change: dict) -> None:
        new = set_speed(change["new"])
        if on_change is not None:
            on_change(new)

    buttons.observe(changed, "value")
    return buttons


#: CSS that practica's widgets carry inside themselves (an HTML widget's ``<style>`` applies to the
#: whole page while the widget is shown; JupyterLab and Notebook 7 keep it):
#:
#: - a note of class ``practica-when-gone`` is hidden until the page cuts the widget off its kernel.
#:   On *Restart Kernel* JupyterLab's widget manager marks every widget view
#:   ``jupyter-widgets-disconnected`` (it sets each model's ``comm_live`` to false), and from then
#:   on the page takes no more updates from the old kernel: neither display updates nor widget
#:   messages. So what must show after a restart ("interrupted at t = ... s", "these buttons no
#:   longer reach a kernel") is sent ahead, hidden, and the page shows it by itself.
#: - a live view's plain picture (the copy a saved notebook keeps, right after the widget that
#:   shows the same frames) is hidden while that widget is on screen: one picture, never two.
WIDGET_CSS = """<style>
.practica-when-gone { display: none; }
.jupyter-widgets-disconnected .practica-when-gone { display: block; }
.practica-gone-note .practica-when-gone { color: #8250df; font-weight: bold; }
.jp-OutputArea-child:has(.practica-live-view) + .jp-OutputArea-child { display: none; }
.practica-live-view { position: relative; }
.practica-live-row { gap: 8px; }
.practica-live-view > .practica-restart-note {
  position: absolute; left: 0; right: 0; bottom: 10px; height: auto; min-height: 0;
  justify-content: center; pointer-events: none; }
.practica-restart-note .practica-when-gone {
  width: fit-content; margin: 0 auto; background: #b42318; color: white; font-weight: bold; border-radius: 6px; padding: 2px 8px; }
</style>"""


def widget_css():
    """An invisible widget carrying :data:`WIDGET_CSS` (put it inside a box that is shown)."""
    import ipywidgets as w

    return w.HTML(WIDGET_CSS, layout=w.Layout(display="none"))


def gone_note(text: str):
    """A line that shows only once the page has cut this widget off its kernel (a restart):
    ``text`` says what no longer works and what to run again. Carries :data:`WIDGET_CSS`."""
    import html

    import ipywidgets as w

    note = w.HTML(f"<div class='practica-when-gone'>{html.escape(text)}</div>{WIDGET_CSS}")
    note.add_class("practica-gone-note")
    return note


__all__ = ["FRAME_RATE_HZ", "MAX_LAG_S", "RECORD_PERIOD_S", "WIDGET_CSS", "LivePicture", "SPEEDS", "Pacer", "Picture", "current_speed", "display_mode",
           "in_kernel", "is_live", "parse_speed", "playback_speed", "png_bytes", "set_speed",
           "speed_label", "speed_widget", "gone_note", "widget_css"]
