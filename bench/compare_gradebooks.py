"""One class graded at two commits, compared cell by cell: proof that a change moved no grade.

    .venv/bin/python bench/compare_gradebooks.py BASE [--head REV] [--class-size N] [--workers N]
        [--course-key FILE] [--rubric FILE] [--scenarios DIR] [--cases a,b] [--keep DIR]

The class is made once, from this checkout: each kept submission of the tests
(``tests/data/submissions/*`` and ``tests/data/redteam/*``, less those whose files hold a
``__KEY__`` placeholder: a test fills those in, they need its set-up) laid over the template
``assignments/`` and packed by ``practica submit --student sNNNN --name CASE``. With
``--class-size N`` the cases are repeated in turn up to N zips, each with its own student ID
(so its own hash and varied inputs, as a real class); a repeated copy of an Assignment 3 node
that spells the honest node's gains (``"k_rep": 0.25, ...``) gets its own, drawn per student
(:data:`GAINS`), and every third such copy also the classic quarter-turn bug
(:data:`QUARTER_TURN`), so the class spreads over passes, partial credit, timeouts, collisions,
shut bonus gates and drives whose feedback names a failed bug check (``--same-gains``: plain
copies). The same zips, the same course key
(``--course-key``, or a new one made for the run), the same ``--rubric`` and ``--scenarios``
are then graded by ``practica grade ZIP... --gradebook`` of each commit, one after the other:

- **base**: BASE checked out as a git worktree under ``.bench/`` with a venv of its own made by its
  own ``scripts/bootstrap_venv.sh`` (:func:`suite_vs_baseline.baseline_checkout`; the extras of
  this checkout's venv unless ``--base-extras``);
- **head**: this checkout with this venv (or ``--head REV``, checked out the same way as BASE).

Then every output is compared, and every difference printed:

- the gradebook CSV: the header (names and order), the rows (by ``submission``), every cell;
- its sidecar ``FILE.meta.json`` (maxima, keys, rubric, hand scores);
- each submission's report ``FILE_reports/NAME.json``, field by field, item by item;
- each feedback file ``FILE_feedback/NAME.md`` and ``NAME.txt`` (line by line) and ``NAME.json``
  (field by field);
- the similarity pairs, cell by cell: ``FILE.similarity.csv`` (``similarity.csv`` beside the
  gradebook, as a practica before the files were named after their gradebook wrote it).

Ignored, and only these (:data:`IGNORED`): fields that are times or paths, and the grader's
fingerprint ``keys.grader`` (a hash of practica's own files, which differs between any two commits
by design: it is what makes ``--resume`` regrade after an upgrade). It prints both wall times and
exits 1 on any difference (2 when a commit could not grade at all).

For a large class (issue #27: ``--class-size 200 --workers N``), a submission takes a few seconds
to 15 s of one core (the honest nodes run the 14 scenarios of the default rubric), and the two
gradings run one after the other, so the wall time is about twice the class's CPU time divided
by the workers. ``--keep DIR`` keeps the class and both gradebooks.
"""

from __future__ import annotations

import argparse
import csv
import difflib
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from suite_vs_baseline import BENCH_DIR, ROOT, baseline_checkout  # noqa: E402

PYTHON = Path(sys.executable)
CASE_DIRS = (ROOT / "tests" / "data" / "submissions", ROOT / "tests" / "data" / "redteam")
PLACEHOLDER = re.compile(r"__[A-Z][A-Z0-9_]*__")
BOOK = "grades.csv"
#: the honest node's gains a student might have chosen instead (each drawn per repeated copy)
GAINS = {"k_rep": (0.15, 0.45), "influence": (0.35, 0.9), "v_max": (0.45, 0.9), "k_w": (1.1, 2.2)}
#: the classic "wrapped the yaw wrong" bug (tests/test_grading_secret.py), in the honest node's words
QUARTER_TURN = ("    x, y, th = robot_pose\n",
                "    x, y, th = robot_pose\n    th = math.fmod(th, math.pi / 2)  # wrong: wraps to a quarter turn\n")

#: what is not compared, each with why. Paths: JSON keys whose value is a path on the grading
#: machine; times: wall seconds and clock times (a run's, not the submission's); the grader's
#: fingerprint (differs between any two commits by design)
IGNORED = {
    ("keys", "grader"): "a hash of practica's own files: differs between any two commits by design",
}
#: JSON keys (anywhere) that hold a time or a path
TIME_KEYS = re.compile(r"^(seconds|elapsed|elapsed_s|wall|wall_s|wall_seconds|duration|duration_s|time_s|"
                       r"took_s|graded_at|started|finished)$")
PATH_KEYS = re.compile(r"^(path|dir|folder|tmp|tmpdir|cwd)$")


def cases(names: list[str] | None = None) -> list[Path]:
    """The kept submissions that grade without a test's set-up (no ``__KEY__`` placeholder)."""
    found = []
    for d in CASE_DIRS:
        for case in sorted(p for p in d.iterdir() if p.is_dir()):
            texts = [f.read_text(encoding="utf-8", errors="replace") for f in case.rglob("*") if f.is_file()]
            if any(PLACEHOLDER.search(t) for t in texts):
                continue
            if names and case.name not in names:
                continue
            found.append(case)
    if names:
        missing = set(names) - {c.name for c in found}
        if missing:
            raise SystemExit(f"--cases: no such case without placeholders: {', '.join(sorted(missing))}")
    return found


def vary(folder: Path, k: int) -> int:
    """A repeated copy's Assignment 3 nodes with gains of its own (and, every third copy, the
    quarter-turn bug), drawn from ``k`` (the same class for the same size); how many files changed."""
    rng = random.Random(k)
    changed = 0
    for node in sorted((folder / "assignment3").glob("*.py")):
        text = node.read_text(encoding="utf-8")
        if not all(f'"{name}": ' in text for name in GAINS):
            continue
        for name, (lo, hi) in GAINS.items():
            text = re.sub(rf'"{name}": [-+0-9.eE]+', f'"{name}": {rng.uniform(lo, hi):.3f}', text, count=1)
        if k % 3 == 0 and QUARTER_TURN[0] in text:
            text = text.replace(*QUARTER_TURN)
        node.write_text(text, encoding="utf-8")
        changed += 1
    return changed


def build_class(folder: Path, chosen: list[Path], size: int, python: Path, same_gains: bool = False) -> list[Path]:
    """``size`` zips ``folder/class/sNNNN.zip``, the cases in turn over the template assignments
    (repeated copies varied: :func:`vary`, unless ``same_gains``)."""
    src, out = folder / "src", folder / "class"
    out.mkdir(parents=True)
    calls = []
    varied = 0
    for k in range(size):
        case = chosen[k % len(chosen)]
        sid = f"s{k + 1:04d}"
        dest = src / sid / "assignments"
        shutil.copytree(ROOT / "assignments", dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        shutil.copytree(case, dest, dirs_exist_ok=True)
        if k >= len(chosen) and not same_gains:
            varied += bool(vary(dest, k))
        calls.append(["submit", "--assignments", str(dest), "--student", sid, "--name", case.name,
                      "--output", str(out / f"{sid}.zip")])
    # one process for every zip (the public `practica submit`, through practica.cli.main), in a
    # folder without notebooks/ (the default --notebooks is then skipped)
    script = ("import json, sys\nfrom practica.cli import main\n"
              "for argv in json.load(sys.stdin):\n    assert main(argv) == 0, argv\n")
    made = subprocess.run([str(python), "-c", script], input=json.dumps(calls), text=True, cwd=src,
                          capture_output=True, check=False)  # its warnings: no recording of notebook 02
    if made.returncode != 0:
        raise SystemExit(f"practica submit failed:\n{made.stderr[-3000:]}")
    if varied:
        print(f"class: {varied} repeated copies with gains of their own", flush=True)
    return [out / f"s{k + 1:04d}.zip" for k in range(size)]


def grade(label: str, python: Path, cwd: Path, zips: list[Path], book: Path, a: argparse.Namespace,
          key: Path) -> float:
    """``practica grade ZIPS --gradebook BOOK`` of one commit; its wall seconds."""
    book.parent.mkdir(parents=True)
    cmd = [str(python), "-m", "practica.cli", "grade", *map(str, zips), "--gradebook", str(book),
           "--course-key", str(key), "--workers", str(a.workers), "-q"]
    if a.rubric:
        cmd += ["--rubric", str(Path(a.rubric).resolve())]
    if a.scenarios:
        cmd += ["--scenarios", str(Path(a.scenarios).resolve())]
    env = {k: v for k, v in os.environ.items() if k not in ("PRACTICA_COURSE", "PRACTICA_COURSE_KEY", "PYTHONPATH")}
    t0 = time.monotonic()
    out = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=False)
    wall = time.monotonic() - t0
    if out.returncode not in (0, 1):  # 1: graded, with grader errors (their rows say so; compared as any row)
        print(f"{label}: practica grade exited {out.returncode}\n{out.stderr[-3000:]}", file=sys.stderr)
        raise SystemExit(2)
    summary = out.stdout.strip().splitlines()[0] if out.stdout.strip() else ""
    if out.returncode == 1:
        summary += "  [exit 1: grader errors]"
    print(f"{label:>5}: {wall:7.1f} s wall   {summary}", flush=True)
    return wall


# --------------------------------------------------------------------------------- comparing
def ignored(path: tuple[str, ...]) -> bool:
    """A JSON field not compared (:data:`IGNORED`, a time or a path)."""
    if path[-2:] in IGNORED or path in IGNORED:
        return True
    last = path[-1] if path else ""
    return bool(TIME_KEYS.match(last) or PATH_KEYS.match(last))


def json_diff(a: Any, b: Any, where: tuple[str, ...] = ()) -> Iterator[str]:
    """Every difference between two JSON values, as ``path: base -> head`` (items by position)."""
    if where and ignored(where):
        return
    if isinstance(a, dict) and isinstance(b, dict):
        for k in list(a) + [k for k in b if k not in a]:
            if k not in b:
                if not ignored((*where, str(k))):
                    yield f"{'.'.join((*where, str(k)))}: only in base ({_short(a[k])})"
            elif k not in a:
                if not ignored((*where, str(k))):
                    yield f"{'.'.join((*where, str(k)))}: only in head ({_short(b[k])})"
            else:
                yield from json_diff(a[k], b[k], (*where, str(k)))
        return
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            yield f"{'.'.join(where)}: {len(a)} entries in base, {len(b)} in head"
        for n, (x, y) in enumerate(zip(a, b, strict=False)):
            label = x.get("id") if isinstance(x, dict) and isinstance(y, dict) and x.get("id") == y.get("id") else n
            yield from json_diff(x, y, (*where, f"[{label}]"))
        return
    if a != b or type(a) is not type(b):
        yield f"{'.'.join(where) or '(value)'}: {_short(a)} -> {_short(b)}"


def _short(v: Any, n: int = 160) -> str:
    text = json.dumps(v, sort_keys=True, default=str)
    return text if len(text) <= n else text[:n] + "..."


def _csv(path: Path) -> tuple[list[str], list[list[str]]]:
    """The raw cells (no unquoting of csvsafe's mark: equal files have equal raw cells)."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    return (rows[0], rows[1:]) if rows else ([], [])


def table_diff(name: str, base: Path, head: Path, key: tuple[str, ...]) -> Iterator[str]:
    """Header, then every cell of every row (rows matched by their ``key`` columns)."""
    if not base.is_file() or not head.is_file():
        if base.is_file() != head.is_file():
            yield f"{name}: only in {'base' if base.is_file() else 'head'}"
        return
    hb, rb = _csv(base)
    hh, rh = _csv(head)
    if hb != hh:
        yield f"{name}: header differs: only in base {[c for c in hb if c not in hh]}, only in head " \
              f"{[c for c in hh if c not in hb]}" + ("" if set(hb) != set(hh) else " (same columns, another order)")

    def keyed(header: list[str], rows: list[list[str]]) -> list[tuple[str, dict[str, str]]]:
        cells = [dict(zip(header, r, strict=True)) for r in rows]
        return [(" / ".join(c.get(k, "") for k in key), c) for c in cells]

    kb, kh = keyed(hb, rb), keyed(hh, rh)
    ib, ih = dict(kb), dict(kh)
    if [k for k, _ in kb] != [k for k, _ in kh]:
        yield f"{name}: rows in another order or another set: only in base {sorted(set(ib) - set(ih))}, " \
              f"only in head {sorted(set(ih) - set(ib))}"
    for k in [k for k, _ in kb if k in ih]:
        for col in dict.fromkeys([*hb, *hh]):
            x, y = ib[k].get(col), ih[k].get(col)
            if x != y:
                yield f"{name}: row {k}, column {col}: {x!r} -> {y!r}"


def files_diff(name: str, base: Path, head: Path, suffix: str) -> Iterator[str]:
    """Per file of ``base``/``head`` (JSON field by field, text line by line)."""
    fb = {p.name for p in base.glob(f"*{suffix}")} if base.is_dir() else set()
    fh = {p.name for p in head.glob(f"*{suffix}")} if head.is_dir() else set()
    for f in sorted(fb ^ fh):
        yield f"{name}/{f}: only in {'base' if f in fb else 'head'}"
    for f in sorted(fb & fh):
        if suffix == ".json":
            a = json.loads((base / f).read_text(encoding="utf-8"))
            b = json.loads((head / f).read_text(encoding="utf-8"))
            for d in json_diff(a, b):
                yield f"{name}/{f}: {d}"
        else:
            a, b = (base / f).read_text(encoding="utf-8"), (head / f).read_text(encoding="utf-8")
            if a != b:
                lines = difflib.unified_diff(a.splitlines(), b.splitlines(), "base", "head", lineterm="", n=0)
                yield f"{name}/{f}: text differs\n    " + "\n    ".join(list(lines)[2:40])


def compare(base: Path, head: Path) -> list[str]:
    """Every difference between two batches' outputs (``base``/``head``: their gradebook CSVs)."""
    out: list[str] = []
    out += table_diff(base.name, base, head, ("submission",))
    meta_b, meta_h = base.with_name(base.stem + ".meta.json"), head.with_name(head.stem + ".meta.json")
    if meta_b.is_file() and meta_h.is_file():
        out += [f"{meta_b.name}: {d}" for d in json_diff(json.loads(meta_b.read_text()), json.loads(meta_h.read_text()))]
    elif meta_b.is_file() != meta_h.is_file():
        out.append(f"{meta_b.name}: only in {'base' if meta_b.is_file() else 'head'}")
    for folder, suffixes in (("_reports", (".json",)), ("_feedback", (".json", ".md", ".txt"))):
        for suffix in suffixes:
            out += files_diff(base.stem + folder, base.with_name(base.stem + folder),
                              head.with_name(head.stem + folder), suffix)
    out += table_diff("similarity pairs", pairs_file(base), pairs_file(head), ("a", "b"))
    return out


def pairs_file(book: Path) -> Path:
    """The similarity pairs of ``book``: ``FILE.similarity.csv``, or an older practica's ``similarity.csv``."""
    named = book.with_name(book.stem + ".similarity.csv")
    return named if named.is_file() else book.with_name("similarity.csv")


def _venv_extras() -> str:
    """The extras this checkout's venv was made with (its bootstrap stamp), for BASE's venv."""
    stamps = sorted((PYTHON.parent.parent).glob(".practica-installed-*"))
    name = stamps[-1].name.removeprefix(".practica-installed-") if stamps else "test"
    return "" if name == "base" else name


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("base", help="the commit to compare with (e.g. `git merge-base HEAD main`)")
    ap.add_argument("--head", metavar="REV", help="grade this commit instead of this checkout (in its own worktree)")
    ap.add_argument("--class-size", type=int, default=0, metavar="N",
                    help="N zips, the cases in turn with their own student IDs (default: each case once)")
    ap.add_argument("--workers", type=int, default=2, metavar="N", help="practica grade --workers (default 2)")
    ap.add_argument("--course-key", metavar="FILE", help="the course key for both (default: a new one for this run)")
    ap.add_argument("--rubric", metavar="FILE", help="practica grade --rubric, for both (default: the default rubric)")
    ap.add_argument("--scenarios", metavar="DIR", help="practica grade --scenarios (hidden scenarios), for both")
    ap.add_argument("--cases", metavar="A,B", help="only these cases (names of their folders)")
    ap.add_argument("--same-gains", action="store_true",
                    help="repeated copies as they are (default: their honest nodes get gains of their own)")
    ap.add_argument("--base-extras", default=None, help="the extras of BASE's venv (default: this venv's)")
    ap.add_argument("--keep", metavar="DIR", help="make the class and the gradebooks in DIR and keep them")
    a = ap.parse_args(argv)
    chosen = cases(a.cases.split(",") if a.cases else None)
    size = a.class_size or len(chosen)
    extras = a.base_extras if a.base_extras is not None else _venv_extras()
    print(f"class: {size} submissions from {len(chosen)} cases ({', '.join(c.name for c in chosen)}); "
          f"rubric {a.rubric or 'default'}; {a.workers} workers", flush=True)
    BENCH_DIR.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="compare-", dir=BENCH_DIR) as tmp:
        work = Path(a.keep).resolve() if a.keep else Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        key = Path(a.course_key).resolve() if a.course_key else work / "course.key"
        if not a.course_key:
            key.write_text(os.urandom(32).hex() + "\n")
            key.chmod(0o600)
        with baseline_checkout(a.base, extras) as base_tree:
            base_python = base_tree / ".venv" / "bin" / "python"
            zips = build_class(work, chosen, size, base_python, a.same_gains)  # the older practica's zips: both must read them
            t_base = grade("base", base_python, base_tree, zips, work / "base" / BOOK, a, key)
        if a.head:
            with baseline_checkout(a.head, extras, label="head") as head_tree:
                t_head = grade("head", head_tree / ".venv" / "bin" / "python", head_tree, zips, work / "head" / BOOK,
                               a, key)
        else:
            t_head = grade("head", PYTHON, ROOT, zips, work / "head" / BOOK, a, key)
        diffs = compare(work / "base" / BOOK, work / "head" / BOOK)
        for d in diffs:
            print(f"DIFF {d}")
        print(f"base {a.base}: {t_base:.1f} s; head {a.head or 'this checkout'}: {t_head:.1f} s "
              f"(head / base {t_head / t_base:.2f}); {size} submissions, {a.workers} workers; "
              f"{len(diffs)} difference(s)" + (f"; kept in {work}" if a.keep else ""))
    return 1 if diffs else 0


if __name__ == "__main__":
    raise SystemExit(main())
