"""Screenshots the browser tests look at: the saved image must be a real picture, and the named
elements must be on it (visible, inside the viewport when asked) and must not overlap."""

from __future__ import annotations

from pathlib import Path

from ._lab import ARTIFACTS

SHOTS = ARTIFACTS / "during_runs"


def boxes(page, selectors: dict[str, str], attempts: int = 20) -> dict[str, dict]:
    """Bounding box (x, y, width, height in CSS px) of the first visible match of each selector.

    A live view replaces its ``<img>`` with every frame, so the element a locator resolved can be
    detached before its box is read (``bounding_box`` then answers None). Such a miss is retried a
    bounded number of times, 0.25 s apart; an element that never shows still fails.
    """
    out = {}
    for name, sel in selectors.items():
        box = None
        for _ in range(attempts):
            loc = page.locator(sel).locator("visible=true").first
            try:
                box = loc.bounding_box(timeout=10_000)
            except Exception:  # playwright's Error: detached while being measured
                box = None
            if box is not None and box["width"] > 0 and box["height"] > 0:
                break
            page.wait_for_timeout(250)
        assert box is not None and box["width"] > 0 and box["height"] > 0, f"{name} ({sel}) is not visible"
        out[name] = box
    return out


def _overlap(a: dict, b: dict) -> bool:
    return (a["x"] < b["x"] + b["width"] - 1 and b["x"] < a["x"] + a["width"] - 1
            and a["y"] < b["y"] + b["height"] - 1 and b["y"] < a["y"] + a["height"] - 1)


def shot(page, name: str, selectors: dict[str, str], *, in_viewport: bool = False,
         apart: bool = True) -> tuple[Path, dict[str, dict]]:
    """Screenshot the viewport to ``SHOTS/name.png`` and check it and the elements on it."""
    from PIL import Image, ImageStat

    SHOTS.mkdir(parents=True, exist_ok=True)
    path = SHOTS / f"{name}.png"
    page.screenshot(path=str(path))
    assert path.stat().st_size > 5_000, f"{path} is (nearly) empty"
    with Image.open(path) as img:
        stat = ImageStat.Stat(img.convert("L"))
        assert stat.stddev[0] > 5, f"{path} is a blank picture"
        width, height = img.size
    found = boxes(page, selectors)
    if in_viewport:
        vw, vh = page.viewport_size["width"], page.viewport_size["height"]
        for n, b in found.items():
            assert b["x"] >= 0 and b["y"] >= 0 and b["x"] + b["width"] <= vw + 1 and b["y"] + b["height"] <= vh + 1, \
                f"{n} is not wholly on a {vw}x{vh} screen: {b}"
    if apart:
        names = list(found)
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                assert not _overlap(found[a], found[b]), f"{a} and {b} overlap: {found[a]} {found[b]}"
    return path, found
