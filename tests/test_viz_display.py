"""Live views' pacing and display rules, on simulated clocks (no wall-clock thresholds)."""

from __future__ import annotations

import pytest

from practica.viz import display as disp
from practica.viz.display import SPEEDS, Pacer, parse_speed


class FakeClock:
    """A wall clock that only moves when the code under test sleeps (or the test advances it)."""

    def __init__(self) -> None:
        self.t = 1000.0
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.t += seconds


def play(speed, sim_seconds: float = 16.0, step: float = 0.1, render_cost: float = 0.0):
    """A drive of ``sim_seconds`` in ``step`` s steps, the way ForceView.on_step paces it."""
    clock = FakeClock()
    pacer = Pacer(speed, clock=clock, sleep=clock.sleep)
    start = clock.t
    frames = 0
    n = int(round(sim_seconds / step))
    for i in range(n + 1):
        if pacer.frame_due():
            frames += 1
            clock.t += render_cost
        pacer.wait(i * step)
    return clock.t - start, frames


@pytest.mark.parametrize("speed,factor", [("1x", 1.0), ("2x", 2.0), ("5x", 5.0)])
def test_a_watched_run_plays_at_the_chosen_speed_with_at_least_10_frames_per_second(speed, factor):
    wall, frames = play(speed)
    assert wall == pytest.approx(16.0 / factor, rel=1e-6)
    assert frames / wall >= 10.0 - 1e-6
    assert frames / wall <= 10.0 / 0.1 + 1  # never more than one frame per step


def test_max_speed_never_waits_and_renders_only_when_the_wall_clock_moved():
    wall, frames = play("max", render_cost=0.02)
    assert frames >= 1
    clock = FakeClock()
    pacer = Pacer("max", clock=clock, sleep=clock.sleep)
    for i in range(200):
        pacer.wait(i * 0.1)
    assert clock.sleeps == []
    assert [pacer.frame_due() for _ in range(3)] == [True, False, False]  # the clock did not move


def test_a_slow_renderer_is_re_anchored_instead_of_rushing_to_catch_up():
    clock = FakeClock()
    pacer = Pacer("1x", clock=clock, sleep=clock.sleep)
    pacer.wait(0.0)
    clock.t += 2.0  # a 2 s hiccup (rendering, the debugger) at sim t = 0.1
    assert pacer.wait(0.1) == 0.0
    assert pacer.wait(0.2) == pytest.approx(0.1)  # then real time again from there


def test_changing_the_speed_mid_run_does_not_jump():
    clock = FakeClock()
    pacer = Pacer("5x", clock=clock, sleep=clock.sleep)
    for i in range(51):
        pacer.wait(i * 0.1)  # 5 s of sim at 5x: 1 s of wall
    pacer.speed = "1x"
    slept = [pacer.wait(5.0 + i * 0.1) for i in range(1, 11)]
    assert slept[0] == 0.0 and sum(slept) == pytest.approx(0.9)  # 1 s of sim at 1x, no 4 s stall


def test_speed_names_and_bad_speeds():
    assert [parse_speed(k) for k in SPEEDS] == [1.0, 2.0, 5.0, 0.0]
    assert parse_speed("3x") == 3.0 and parse_speed(0.5) == 0.5
    for bad in ("fastest please", -1.0, float("nan")):
        with pytest.raises(ValueError):
            parse_speed(bad)


@pytest.fixture()
def in_kernel(monkeypatch):
    """An IPython kernel with a person behind it (pytest re-sets PYTEST_CURRENT_TEST before each
    phase, so tests call ``clean_env`` in their body)."""
    monkeypatch.setattr(disp, "in_kernel", lambda: True)
    return monkeypatch


def clean_env(monkeypatch):
    for var in ("PRACTICA_LIVE", "CI", "PYTEST_CURRENT_TEST", "PRACTICA_SPEED"):
        monkeypatch.delenv(var, raising=False)


def test_display_mode_rules(in_kernel, monkeypatch):
    clean_env(monkeypatch)
    assert disp.display_mode() == "live"                      # a kernel with a person behind it
    monkeypatch.setenv("PYTEST_CURRENT_TEST", "x.ipynb::Cell 3 (call)")
    assert disp.display_mode() == "headless"                  # nbval's kernel inherits this
    monkeypatch.delenv("PYTEST_CURRENT_TEST")
    monkeypatch.setenv("CI", "true")
    assert disp.display_mode() == "headless"
    monkeypatch.setenv("PRACTICA_LIVE", "1")
    assert disp.display_mode() == "live"                      # forced, even on CI
    monkeypatch.setenv("PRACTICA_LIVE", "0")
    assert disp.display_mode() == "headless"
    monkeypatch.setattr(disp, "in_kernel", lambda: False)
    assert disp.display_mode() == "script"


def test_headless_runs_are_unpaced_and_watched_runs_follow_the_choice(in_kernel, monkeypatch):
    clean_env(monkeypatch)
    monkeypatch.setattr(disp, "_speed", None)
    monkeypatch.setenv("PRACTICA_LIVE", "0")
    assert disp.playback_speed() == 0.0 and disp.playback_speed("1x") == 0.0
    monkeypatch.setenv("PRACTICA_LIVE", "1")
    assert disp.playback_speed() == 1.0                       # real time by default
    monkeypatch.setenv("PRACTICA_SPEED", "max")
    assert disp.playback_speed() == 0.0
    disp.set_speed("5x")
    assert disp.playback_speed() == 5.0 and disp.playback_speed("2x") == 2.0


def test_node_info_goes_to_stdout_in_a_notebook_and_warnings_to_stderr(capsys, monkeypatch):
    import practica

    with practica.Context("sim") as ctx:
        log = ctx.create_node("talker").get_logger()
        monkeypatch.setattr("practica.node.logging._in_notebook_kernel", lambda: True)
        log.info("new goal (1.0, 2.0)")
        log.warn("stalled")
        log.error("no scan")
        out, err = capsys.readouterr()
        assert "[INFO]" in out and "new goal" in out and "[INFO]" not in err
        assert "[WARN]" in err and "[ERROR]" in err and "[WARN]" not in out
        monkeypatch.setattr("practica.node.logging._in_notebook_kernel", lambda: False)
        log.info("outside a notebook")  # scripts and `--json` CLIs: stdout stays clean
        out, err = capsys.readouterr()
        assert out == "" and "outside a notebook" in err


@pytest.mark.parametrize("env,expected", [({}, "headless"), ({"PYTEST_CURRENT_TEST": None}, "live"),
                                          ({"PYTEST_CURRENT_TEST": None, "PRACTICA_LIVE": "0"}, "headless")])
def test_a_real_kernel_started_from_pytest_is_headless_and_a_clean_one_is_watched(env, expected, monkeypatch):
    """nbval/nbclient start kernels from inside pytest: they inherit PYTEST_CURRENT_TEST. A kernel
    started by JupyterLab has no such marker and counts as watched."""
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    for var in ("CI", "PRACTICA_LIVE"):
        monkeypatch.delenv(var, raising=False)
    for var, value in env.items():
        if value is None:
            monkeypatch.delenv(var, raising=False)
        else:
            monkeypatch.setenv(var, value)
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "from practica.viz.display import display_mode\nprint(display_mode())")])
    import os

    kernel_env = dict(os.environ)
    if "PYTEST_CURRENT_TEST" in env and env["PYTEST_CURRENT_TEST"] is None:
        kernel_env.pop("PYTEST_CURRENT_TEST", None)  # pytest re-sets it each phase: drop it here
    nbclient.NotebookClient(nb, kernel_name="python3", timeout=120).execute(env=kernel_env)
    assert nb.cells[0].outputs[0]["text"].strip() == expected


def _png(shade: int) -> bytes:
    from PIL import Image

    return disp.png_bytes(Image.new("RGB", (40, 30), (shade, shade, shade)))


def test_a_live_picture_plays_every_frame_and_its_record_follows_once_a_second(monkeypatch):
    """The widget gets every frame; the plain record (the saved notebook's copy) once a (simulated)
    second and the last frame; the page's restart note carries the latest frame's t."""
    pytest.importorskip("ipywidgets")
    import IPython.display

    class Handle:  # what display(..., display_id=True) returns in a kernel
        def __init__(self, obj):
            self.shown = [obj]

        def update(self, obj):
            self.shown.append(obj)

    monkeypatch.setattr(IPython.display, "display", lambda obj, display_id=False: Handle(obj))
    clock = FakeClock()
    monkeypatch.setattr(disp.time, "monotonic", clock)
    live = disp.LivePicture()
    live.show(_png(0))
    frames = [_png(20 * i) for i in range(1, 10)]
    for i, png in enumerate(frames, 1):
        clock.t += 0.1
        live.update(png, t=0.1 * i)
    assert bytes(live._image.value) == frames[-1] and live._image.layout.width == "40px"
    assert live.record.updates == 1 and live.record.last_png == frames[0]
    assert "interrupted at t = 0.9 s: the kernel was restarted" in live._note.value
    assert "practica-when-gone" in live._note.value
    live.note("")                          # the run ended by itself: nothing to show after a restart
    live.update(_png(255), final=True)
    assert live.record.updates == 2 and live.record.last_png == _png(255) and live._note.value == ""
    handle = live.handle
    live.retire()                          # the widget gives way to the record
    assert live.handle is None and handle.shown[-1].data == "", "the widget's output is emptied"
    live.update(_png(1))
    live.update(_png(2))
    assert live.record.updates == 4, "after retiring, every frame goes to the record"


def test_the_page_shows_gone_notes_only_when_widgets_are_cut_off():
    css = disp.WIDGET_CSS
    assert ".practica-when-gone { display: none; }" in css
    assert ".jupyter-widgets-disconnected .practica-when-gone { display: block; }" in css
    assert ".jp-OutputArea-child:has(.practica-live-view) + .jp-OutputArea-child { display: none; }" in css
