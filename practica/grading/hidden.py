"""The hidden scenarios of ``--scenarios DIR``, checked as they travel, before anything is graded.

Only the folder travels to a grader's worker (packed as zip bytes into every task:
:mod:`practica.grading.batch.tasks`), so a world that reads a file outside it (an include by
``../../common/...``, an absolute path, a map image beside the folder) loads here and fails on
the worker: every student would lose that scenario's points to the grader's own mistake (issue
#25). So the folder is packed once (:func:`travelling`), unpacked into an empty folder by the one
extractor, and each scenario's world is loaded *from that copy*, confined to it
(``load_world(within=)``): a file outside is refused with the scenario, the world file, the line
and the include named, and what to do. A scenario file that does not travel (a symlink, a cache
folder) is refused too. A single ``practica grade`` grades from such a copy as well, so one
submission graded alone, in a batch on local workers and on Dask meets the same files.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import yaml

from practica.nav.scenario import ScenarioError, load_scenario
from practica.worlds.errors import WorldFileError

from .intake import archive
from .intake.folder import pack_folder
from .items import GradeError, hidden_files


def _shown(text: str, copy: Path, original: Path) -> str:
    """``text`` with the unpacked copy's paths written as the instructor's folder."""
    for p in {str(copy.resolve()), str(copy), os.path.realpath(copy)}:
        text = text.replace(p, str(original))
    return text


def travelling(hidden_dir: str | Path) -> bytes:
    """The folder's files as the zip bytes every task carries, once each scenario's world is known
    to load from them alone; else a :class:`GradeError` saying which file reaches outside."""
    folder = Path(hidden_dir)
    if not folder.is_dir():
        raise GradeError(f"--scenarios {folder}: not a folder")
    try:
        data = pack_folder(folder)
    except archive.ArchiveError as exc:
        raise GradeError(f"--scenarios {exc}") from None
    with tempfile.TemporaryDirectory(prefix="practica-hidden-") as tmp:
        copy = Path(tmp) / "scenarios"
        archive.extract(data, copy, f"--scenarios {folder}")
        check_copy(copy, folder)
    return data


def unpack(data: bytes, dest: Path, shown: str | Path = "--scenarios") -> Path:
    """The travelling bytes (:func:`travelling`) unpacked under ``dest``: the folder to grade with."""
    archive.extract(data, dest, shown)
    return dest


def check_copy(copy: Path, original: Path) -> None:
    """Every hidden scenario of ``original`` is in ``copy`` (what travels), and its world loads from
    ``copy`` alone."""
    # here, not at the top: practica.sim loads the simulator (numba), which every `practica` command
    # that builds the parser (and imports the batch's modules for `grades rescore`) would pay for
    from practica.sim.loader import load_world

    mine = [p.name for p in hidden_files(original)]
    theirs = {p.name for p in hidden_files(copy)} if any(copy.glob("*.y*ml")) else set()
    lost = [n for n in mine if n not in theirs]
    if lost:
        raise GradeError(f"--scenarios {original}: {', '.join(lost)} would not travel to the grader's workers (a "
                         "symlink, or in a cache folder): put the file itself in the folder")
    root = Path(os.path.realpath(copy))
    for f in hidden_files(copy):
        where = f"--scenarios {original}: hidden scenario {f.name}"
        world = _world_key(f)
        if world is not None and not Path(os.path.realpath(f.parent / world)).is_relative_to(root):
            raise GradeError(f"{where}: its world {world!r} is outside the folder; only the folder travels to the "
                             f"grader's workers: copy the world into {original} and name it by a path inside")
        try:
            sc = load_scenario(f)
            load_world(sc.world, seed=sc.seed, within=root)
        except ScenarioError as exc:
            raise GradeError(_shown(f"hidden scenario: {exc}", copy, original)) from None
        except WorldFileError as exc:
            raise GradeError(_shown(
                f"{where}: its world does not load from the folder alone ({exc}); only the folder travels to the "
                f"grader's workers: copy what it names into {original} and include it by a path inside",
                copy, original)) from None


def _world_key(scenario_file: Path) -> str | None:
    """The scenario's ``world:`` as written (None when absent or not text: :func:`load_scenario` says why)."""
    try:
        data = yaml.safe_load(scenario_file.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError, UnicodeDecodeError):
        return None
    world = data.get("world") if isinstance(data, dict) else None
    return world if isinstance(world, str) and world.strip() else None


__all__ = ["check_copy", "travelling", "unpack"]
