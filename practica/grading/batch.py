"""Grade a whole class: many submissions into one gradebook CSV, on a process pool or a Dask cluster.

``practica grade SUB... --gradebook FILE.csv`` calls :func:`grade_batch`. Each submission (a zip
from ``practica submit``, or an ``assignments/`` folder, or a repository holding one) is one
independent task: :func:`grade_task` runs :func:`practica.grading.grade` on it and returns the
JSON report. Tasks carry the submission's *bytes* (a folder is zipped in memory), the hidden
scenarios and the rubric, never a path, so the same task runs unchanged in a local process pool
(``--workers N``, default: the number of cores) or on any worker of a Dask distributed cluster
(``--dask tls://HOST:PORT --cluster DIR``, the course's mutual-TLS cluster of
:mod:`practica.grading.cluster`; a worker needs only ``pip install practica[cluster]``): the results
are the same either way. An open ``tcp://`` cluster is refused unless it is on this machine
(loopback) or ``--insecure-cluster`` says so, and then every row it grades is marked
(``insecure_cluster`` column, and in its report).

Same submission, same grade: the batch reads the course key once (``--course-key FILE``, else
``PRACTICA_COURSE_KEY``, else ``~/.config/practica/course.key``, created on first use:
:mod:`.secret`) and puts the key's bytes into each task, so every worker derives the same varied
inputs from it and the submission's hash. A course plugin (``--course FILE.py``) travels the same
way, as its text.

What comes out, beside ``FILE.csv``:

- ``FILE.csv``: one row per submission: ``submission`` (its name), ``sha256`` (of the zip, or of a
  folder's files and their relative paths), ``total``, ``max_total``, one column per assignment
  (its points) and one per item id (its points), ``insecure_cluster`` (only when graded with
  ``--insecure-cluster``: the open cluster's address), and ``error`` (empty unless the submission could
  not be graded at all: a broken zip, a folder without assignments, a grader worker that died).
  The columns are the ones the registry declares (:func:`practica.grading.items.columns`), so a
  submission whose module cannot be imported fills the same columns as one that runs.
  It is rewritten after every submission, so an interrupted batch loses nothing;
- ``FILE_reports/NAME.json``: each submission's full report (items, feedback, details);
- once every submission is graded (:func:`practica.grading.feedback.batch_pass`, text only):
  ``similarity.csv`` and ``similarity.html`` (each submission against the others, the known
  sources and ``--against DIR``), the gradebook's ``closest_match`` and ``similarity`` columns, and
  ``FILE_feedback/NAME.md``, the feedback to hand back to each student.

``--resume`` keeps the rows of submissions already graded with the same sha256 (and a report on
disk) and grades only the rest. A submission that breaks the grader's own side becomes an error
row; it never stops the batch.
"""

from __future__ import annotations

import csv
import inspect
import io
import json
import multiprocessing as mp
import os
import re
import shutil
import sys
import tempfile
import time
import zipfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from practica.course import registry

from .grader import GradeError, grade
from .items import columns
from .links import carried_files
from .rubric import RubricError, load_rubric
from .secret import CourseKeyError, read_key
from .submission import folder_files, sha256_file, tree_sha256

FIXED_COLUMNS = ("submission", "sha256", "total", "max_total")
#: written by the similarity pass after the grading (:func:`practica.grading.feedback.batch_pass`)
SIMILARITY_COLUMNS = ("closest_match", "similarity")
#: a row graded on an open cluster (``--insecure-cluster``) has its address here
INSECURE_COLUMN = "insecure_cluster"
#: a submission folder larger than this is refused (an accidental dataset or venv), bytes
MAX_FOLDER_BYTES = 200 * 1024 * 1024


class BatchError(ValueError):
    """The batch itself cannot run (no submissions, an unusable gradebook or scenarios folder)."""


@dataclass(frozen=True)
class Submission:
    """One submission of the batch: its row name, where it is and its content hash."""

    name: str
    path: Path
    sha256: str = ""
    problem: str = ""  # why it cannot even be read (it becomes an error row)


@dataclass
class BatchResult:
    """What a batch did: the gradebook's rows (in submission order), counts, wall time."""

    gradebook: Path
    reports: Path
    rows: list[dict[str, Any]]
    graded: int = 0
    skipped: int = 0
    errors: list[str] = field(default_factory=list)
    seconds: float = 0.0
    #: the similarity pass (None when it was not run) and its wall seconds (feedback files included)
    similarity: Any = None
    similarity_seconds: float = 0.0
    similarity_error: str = ""
    insecure_cluster: str = ""  # the open cluster this batch was graded on (--insecure-cluster), if any


# --------------------------------------------------------------------------------- submissions
def _base_name(path: Path) -> str:
    """``alice`` for ``alice.zip``, ``alice/`` and ``alice/assignments/``."""
    p = path.resolve() if path.exists() else path
    name = p.stem if p.suffix.lower() == ".zip" else p.name
    if name == "assignments" and p.parent.name:
        name = p.parent.name
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "submission"


def find_submissions(paths: Iterable[str | Path]) -> list[Submission]:
    """One :class:`Submission` per path, with unique names (``alice``, ``alice-2``) and hashes; a
    path that is neither a zip nor a folder is kept with its ``problem`` (an error row later)."""
    seen: dict[str, int] = {}
    subs = []
    for raw in paths:
        path = Path(raw)
        base = _base_name(path)
        n = seen.get(base, 0) + 1
        seen[base] = n
        name = base if n == 1 else f"{base}-{n}"
        if path.is_file() and path.suffix.lower() == ".zip":
            subs.append(Submission(name, path, sha256_file(path)))
        elif path.is_dir():
            subs.append(Submission(name, path, tree_sha256(path)))
        elif path.exists():
            subs.append(Submission(name, path, sha256_file(path),
                                   problem=f"{path}: not a .zip made by `practica submit` nor a folder"))
        else:
            subs.append(Submission(name, path, "", problem=f"{path}: no such file or folder"))
    return subs


def zip_folder(folder: Path, *, limit: int = MAX_FOLDER_BYTES) -> bytes:
    """The folder's files (less caches and environments) as zip bytes, for a task to carry. An
    ``assignments/`` folder goes in under ``assignments/``, with the project files its answers link
    to (:func:`practica.grading.links.carried_files`, as ``practica submit`` packs them), so its
    links resolve on the worker as they do in the folder."""
    buf = io.BytesIO()
    total = 0
    files = folder_files(folder)
    if folder.resolve().name == "assignments":
        files = [(f"assignments/{rel}", path) for rel, path in files] + carried_files(folder.resolve()).files
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for rel, path in files:
            total += path.stat().st_size
            if total > limit:
                raise BatchError(f"{folder}: more than {limit // 2**20} MB of files; is a dataset or a "
                                 "virtualenv inside it?")
            zf.write(path, rel)
    return buf.getvalue()


# --------------------------------------------------------------------------------- one task
def make_task(sub: Submission, options: dict[str, Any], shared: dict[str, Any]) -> dict[str, Any]:
    """The self-contained, picklable task for one submission (bytes, not paths)."""
    if sub.path.is_dir():
        kind, data = "folder", zip_folder(sub.path)
    else:
        kind, data = "zip", sub.path.read_bytes()
    return {"name": sub.name, "source": str(sub.path), "sha256": sub.sha256, "kind": kind, "data": data,
            "options": dict(options), **shared}


def _grade_accepts(name: str) -> bool:
    return name in inspect.signature(grade).parameters


def _safe_extract(data: bytes, dest: Path) -> None:
    """Unpack zip bytes under ``dest`` refusing absolute paths and ``..`` (a hostile archive)."""
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        for info in zf.infolist():
            target = (dest / info.filename).resolve()
            if not target.is_relative_to(dest.resolve()):
                raise BatchError(f"refusing an archive member outside the folder: {info.filename!r}")
        zf.extractall(dest)


def grade_task(task: dict[str, Any]) -> dict[str, Any]:
    """Grade one task (see :func:`make_task`) wherever it runs; never raises.

    Returns ``{"ok": True, "report": {...}, "seconds": s}`` or ``{"ok": False, "error": "..."}``.
    The report's ``source`` and ``rubric`` are the batch's names for them, not the worker's
    temporary paths, so a report is the same whichever worker made it.
    """
    t0 = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="practica-batch-"))
    try:
        opts = dict(task.get("options") or {})
        if task["kind"] == "zip":
            path = tmp / f"{task['name']}.zip"
            path.write_bytes(task["data"])
        else:
            path = tmp / task["name"]
            path.mkdir()
            _safe_extract(task["data"], path)
        if task.get("scenarios") is not None:
            opts["scenarios"] = str(tmp / "scenarios")
            (tmp / "scenarios").mkdir()
            _safe_extract(task["scenarios"], tmp / "scenarios")
        if task.get("rubric") is not None:
            opts["rubric"] = str(tmp / "rubric.yaml")
            (tmp / "rubric.yaml").write_text(task["rubric"], encoding="utf-8")
        if opts.pop("require_isolation", False):
            if not _grade_accepts("require_isolation"):
                raise BatchError("--require-isolation: this practica's grader cannot enforce isolation")
            opts["require_isolation"] = True
        report = grade(path, course_key=task.get("course_key"), sha256=task["sha256"] or None,
                       course_source=task.get("course"), **opts).to_json()
        report["source"] = task["source"]
        report["rubric"] = task.get("rubric_name") or report.get("rubric")
        return {"ok": True, "report": report, "seconds": time.perf_counter() - t0}
    except Exception as exc:  # noqa: BLE001 - any grader-side failure is this submission's error row
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        for tmp_path in (str(tmp / f"{task['name']}.zip"), str(tmp / task["name"]), str(tmp)):
            msg = msg.replace(tmp_path, task["source"])  # the batch's name for it, not the worker's
        if not isinstance(exc, (GradeError, BatchError)):
            msg = f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__
        return {"ok": False, "error": msg, "seconds": time.perf_counter() - t0}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# --------------------------------------------------------------------------------- executors
def _run_local(tasks: Sequence[Callable[[], dict[str, Any]]], workers: int,
               fn: Callable[[dict[str, Any]], dict[str, Any]] | None = None) -> Iterator[tuple[int, dict[str, Any]]]:
    """(index, result) as tasks finish, on a pool of ``workers`` processes (at most 2 tasks per
    worker in flight: tasks carry bytes). A worker that dies takes only its task's row with it:
    the tasks its death interrupted are retried one by one in fresh processes."""
    fn = fn or grade_task
    ctx = mp.get_context("spawn")  # the parent has threads (progress bar); never fork them
    broken: list[int] = []
    pending = list(range(len(tasks)))[::-1]
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        running: dict[Any, int] = {}
        while pending or running:
            while pending and len(running) < 2 * workers and not broken:
                i = pending.pop()
                running[pool.submit(fn, tasks[i]())] = i
            if not running:
                break
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                i = running.pop(fut)
                try:
                    yield i, fut.result()
                except BrokenProcessPool:
                    broken.append(i)
            if broken:  # the pool is dead: everything still running is lost with it
                broken += list(running.values()) + pending[::-1]
                running.clear()
                pending.clear()
    for i in broken:
        with ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
            try:
                yield i, pool.submit(fn, tasks[i]()).result()
            except BrokenProcessPool:
                yield i, {"ok": False, "error": "the grader's worker process died while grading this submission "
                                                "(killed for memory, or a crash in the grader itself)"}


def _run_dask(tasks: Sequence[Callable[[], dict[str, Any]]], address: str,
              security: Any = None) -> Iterator[tuple[int, dict[str, Any]]]:
    """(index, result) as tasks finish on the Dask distributed cluster at ``address``; with
    ``security`` (the course's mutual TLS, :func:`practica.grading.cluster.course_security`) the
    tasks, and the course secrets inside them, travel only over that encrypted link."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise BatchError("--dask needs the cluster extra: pip install 'practica[cluster]'") from None
    if security is not None:  # a refused certificate in one clear line, not Dask's retries until a timeout
        from .cluster import ClusterError
        from .cluster.serve import probe

        try:
            probe(address, security, "client", timeout=20)
        except ClusterError as exc:
            raise BatchError(f"--dask {exc}") from None
    try:
        client = Client(address, timeout="20s", security=security)
    except (OSError, TimeoutError) as exc:
        raise BatchError(f"--dask {address}: cannot reach the scheduler ({exc})") from None
    try:
        slots = max(1, 2 * sum(client.nthreads().values()))
        pending = list(range(len(tasks)))[::-1]
        index: dict[str, int] = {}
        queue = as_completed()
        in_flight = 0

        def submit_next() -> None:
            nonlocal in_flight
            i = pending.pop()
            fut = client.submit(grade_task, tasks[i](), pure=False, retries=1)
            index[fut.key] = i
            queue.add(fut)
            in_flight += 1

        while pending and in_flight < slots:
            submit_next()
        for fut in queue:
            in_flight -= 1
            i = index.pop(fut.key)
            try:
                result = fut.result()
            except Exception as exc:  # noqa: BLE001 - a worker lost twice, or a cancelled task
                result = {"ok": False, "error": f"the Dask task failed: {type(exc).__name__}: {exc}"}
            fut.release()
            yield i, result
            if pending:
                submit_next()
    finally:
        client.close()


# --------------------------------------------------------------------------------- the gradebook
def _row(sub: Submission, result: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"submission": sub.name, "sha256": sub.sha256}
    if not result.get("ok"):
        row["error"] = result.get("error") or "could not be graded"
        return row
    rep = result["report"]
    row["total"], row["max_total"] = rep["total"], rep["max_total"]
    for a, sub in (rep.get("assignments") or {}).items():
        row[a] = sub["points"]
    for item in rep["items"]:
        row[item["id"]] = item["points"]
    row["error"] = ""
    return row


def _columns(rows: Iterable[dict[str, Any]], declared: Sequence[str] = ()) -> list[str]:
    """The fixed columns, the declared ones (assignments, then items), then any item a row has
    beyond them (Assignment 2's questions follow the student's own headings), then the
    similarity pass's columns and ``error``."""
    extra: list[str] = []
    seen = set(FIXED_COLUMNS) | set(declared) | set(SIMILARITY_COLUMNS) | {"error"}
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                extra.append(k)
    marker = [INSECURE_COLUMN] if INSECURE_COLUMN in extra else []
    extra = [k for k in extra if k != INSECURE_COLUMN]
    return [*FIXED_COLUMNS, *declared, *extra, *SIMILARITY_COLUMNS, *marker, "error"]


def write_gradebook(path: Path, rows: Sequence[dict[str, Any]], declared: Sequence[str] = ()) -> None:
    """Write the CSV atomically (a reader never sees half a file; an interrupted run keeps the last)."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=_columns(rows, declared), restval="", extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(v) for k, v in r.items()})
    os.replace(tmp, path)


def _cell(v: Any) -> Any:
    if isinstance(v, float):
        return f"{v:.2f}".rstrip("0").rstrip(".") if v == v else ""
    return v


def read_gradebook(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        return []
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if rows and not {"submission", "sha256"} <= set(rows[0]):
        raise BatchError(f"{path}: not a practica gradebook (no submission / sha256 columns); refusing to "
                         "overwrite it")
    return rows


def reports_dir(gradebook: Path) -> Path:
    """``FILE_reports/`` beside ``FILE.csv``: each submission's JSON report."""
    return gradebook.with_name(gradebook.stem + "_reports")


# --------------------------------------------------------------------------------- the batch
def _dask_connection(dask: str | None, cluster: str | Path | None, insecure: bool) -> Any:
    """The checked ``--dask`` connection (:func:`practica.grading.cluster.dask_connection`), or None."""
    if not dask:
        if cluster is not None or insecure:
            flag = "--cluster" if cluster is not None else "--insecure-cluster"
            raise BatchError(f"{flag} goes with --dask ADDRESS (the scheduler to grade on)")
        return None
    from .cluster import ClusterError, dask_connection

    try:
        return dask_connection(dask, cluster, insecure=insecure,
                               warn=lambda msg: print(f"warning: {msg}", file=sys.stderr))
    except ClusterError as exc:
        raise BatchError(str(exc)) from None


def grade_batch(paths: Sequence[str | Path], gradebook: str | Path, *, workers: int | None = None,
                dask: str | None = None, cluster: str | Path | None = None, insecure_cluster: bool = False,
                scenarios: str | Path | None = None, rubric: str | Path | None = None,
                timeout: float | None = None, verify: bool = True, resume: bool = False,
                require_isolation: bool = False, progress: bool = True,
                course_key: str | Path | bytes | None = None, course: str | Path | None = None,
                against: str | Path | None = None, hand_back: bool = True) -> BatchResult:
    """Grade every submission in ``paths`` into ``gradebook`` (CSV) and its reports folder.

    ``workers``: local processes (default ``os.cpu_count()``); ``dask``: a scheduler address
    instead, ``tls://`` with ``cluster`` (the course folder of ``practica cluster init``), or
    ``tcp://`` on this machine, or anywhere with ``insecure_cluster`` (every row is marked).
    ``course_key``: the key file (or the key's bytes); None: ``PRACTICA_COURSE_KEY`` or the
    default file, created on first use. ``course``: a course plugin file (its assignments are
    graded too). The other options are :func:`practica.grading.grade`'s, the same for every
    submission. ``hand_back``: then compare the submissions (also with the known sources and the
    earlier years' files in ``against``) and write one feedback file each
    (:func:`.feedback.batch_pass`).
    """
    t0 = time.perf_counter()
    connection = _dask_connection(dask, cluster, insecure_cluster)  # refused before anything is written
    book = Path(gradebook)
    if book.suffix.lower() != ".csv":
        raise BatchError(f"--gradebook {book}: give a .csv file name")
    if not paths:
        raise BatchError("no submissions given")
    if require_isolation and not _grade_accepts("require_isolation"):
        raise BatchError("--require-isolation: this practica's grader cannot enforce isolation yet")
    if book.parent and not book.parent.is_dir():
        raise BatchError(f"--gradebook {book}: folder {book.parent} does not exist")
    if against is not None and not Path(against).is_dir():
        raise BatchError(f"--against {against}: not a folder")
    shared: dict[str, Any] = {"scenarios": None, "rubric": None, "rubric_name": str(rubric) if rubric else None}
    if scenarios is not None:
        sdir = Path(scenarios)
        if not sdir.is_dir():
            raise BatchError(f"--scenarios {sdir}: not a folder")
        shared["scenarios"] = zip_folder(sdir)
    if rubric is not None:
        rpath = Path(rubric)
        if not rpath.is_file():
            raise BatchError(f"--rubric {rpath}: no such file")
        shared["rubric"] = rpath.read_text(encoding="utf-8")
    try:
        key = bytes(course_key) if isinstance(course_key, (bytes, bytearray)) else read_key(course_key)
    except CourseKeyError as exc:
        raise BatchError(str(exc)) from None
    shared["course_key"] = key  # bytes inside each task: never a command line or an environment variable
    if course is not None:
        cpath = Path(course)
        if not cpath.is_file():
            raise BatchError(f"--course {cpath}: no such file")
        shared["course"] = cpath.read_text(encoding="utf-8")
    try:
        with registry.course(course):
            declared = columns(load_rubric(rubric), Path(scenarios) if scenarios is not None else None)
    except (registry.CourseError, RubricError, GradeError) as exc:
        raise BatchError(str(exc)) from None
    options: dict[str, Any] = {"timeout": timeout, "verify": verify}
    if require_isolation:
        options["require_isolation"] = True

    previous = read_gradebook(book)  # also refuses to overwrite a CSV that is not a gradebook
    subs = find_submissions(paths)
    reports = reports_dir(book)
    reports.mkdir(parents=True, exist_ok=True)
    old = {r["submission"]: r for r in previous} if resume else {}
    rows: dict[str, dict[str, Any]] = {}
    if resume:  # rows of submissions not in this batch are kept, in their order
        names = {s.name for s in subs}
        rows.update({k: v for k, v in old.items() if k not in names})
    result = BatchResult(book, reports, [], insecure_cluster=connection.insecure if connection else "")
    todo: list[Submission] = []
    for s in subs:
        prev = old.get(s.name)
        if (prev is not None and s.sha256 and prev.get("sha256") == s.sha256 and not prev.get("error")
                and (reports / f"{s.name}.json").is_file()):
            rows[s.name] = prev
            result.skipped += 1
        elif s.problem:
            rows[s.name] = {"submission": s.name, "sha256": s.sha256, "error": s.problem}
            result.errors.append(f"{s.name}: {s.problem}")
        else:
            rows[s.name] = {"submission": s.name, "sha256": s.sha256, "error": "not graded yet"}
            todo.append(s)
    write_gradebook(book, list(rows.values()), declared)

    def task_of(s: Submission) -> Callable[[], dict[str, Any]]:
        return lambda: make_task(s, options, shared)

    tasks = [task_of(s) for s in todo]
    if connection is not None:
        stream = _run_dask(tasks, connection.address, connection.security)
    else:
        stream = _run_local(tasks, max(1, int(workers or os.cpu_count() or 1)))
    bar = tqdm(total=len(todo), file=sys.stderr, disable=not progress, unit="submission", dynamic_ncols=True,
               desc="grading")
    try:
        for i, res in stream:
            s = todo[i]
            rows[s.name] = _row(s, res)
            if result.insecure_cluster:
                rows[s.name][INSECURE_COLUMN] = result.insecure_cluster
                if res.get("ok"):
                    res["report"][INSECURE_COLUMN] = result.insecure_cluster
            if res.get("ok"):
                (reports / f"{s.name}.json").write_text(json.dumps(res["report"], indent=2), encoding="utf-8")
                result.graded += 1
            else:
                result.errors.append(f"{s.name}: {res.get('error')}")
            write_gradebook(book, list(rows.values()), declared)
            bar.set_postfix_str(s.name, refresh=False)
            bar.update(1)
    finally:
        bar.close()
    if hand_back:  # the similarity report and the feedback files: text only, no student code runs
        from .feedback import batch_pass

        t1 = time.perf_counter()
        try:
            result.similarity = batch_pass(book, subs, rows, reports, Path(against) if against else None)
        except Exception as exc:  # noqa: BLE001 - the grades are written already; say so, lose nothing
            result.similarity_error = f"{type(exc).__name__}: {exc}"
        write_gradebook(book, list(rows.values()), declared)
        result.similarity_seconds = time.perf_counter() - t1
    result.rows = list(rows.values())
    result.seconds = time.perf_counter() - t0
    return result


__all__ = ["BatchError", "BatchResult", "Submission", "find_submissions", "grade_batch", "grade_task", "make_task",
           "read_gradebook", "reports_dir", "tree_sha256", "write_gradebook", "zip_folder"]
