"""Feedback to hand back: one Markdown file per submission, safe to give the student.

``practica grade ZIPS --gradebook grades.csv`` writes ``grades_feedback/<submission>.md`` beside
the gradebook (:func:`write_feedback`). Each file gives the submission's items, their points and
their feedback lines, by assignment, and nothing a student should not read:

- **no hidden scenario text**: a hidden scenario is "hidden scenario N" with its outcome (reached,
  collided, too slow, failed, not run) and its points, never its name, its feedback (which names
  what was hit, where, and how far) or its id;
- **no other student**: the similarity line says "referred to the instructor" when the
  submission is in a flagged pair, and never with whom or how much;
- **no grader-machine paths**: every absolute path in a feedback line is cut to its file name
  (a traceback's staging folder, a worker's temporary directory);
- **no markup from the student**: feedback lines quote the student's exception messages, so every
  line is escaped for Markdown and HTML before it is written.

The full report (``grades_reports/NAME.json``) stays the instructor's.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import similarity

#: what a flagged submission's similarity line says, and nothing more
REFERRED = "referred to the instructor"
#: an absolute path (POSIX or Windows) of two or more parts, not part of a word or a number
_PATH = re.compile(r"(?<![\w.~])(?:[A-Za-z]:)?(?:[/\\][^\s/\\'\"():,;<>|]+){2,}")
_MD_SPECIAL = re.compile(r"([\\`*_\[\]{}#|~!])")
_OUTCOMES = {"success": "reached the goal", "collision": "collided", "timeout": "did not reach the goal in time",
             "error": "your node failed"}


def feedback_dir(gradebook: Path) -> Path:
    """``FILE_feedback/`` beside ``FILE.csv``."""
    return gradebook.with_name(gradebook.stem + "_feedback")


def scrub_paths(text: str) -> str:
    """``text`` with every absolute path replaced by its last part (the file's own name)."""
    return _PATH.sub(lambda m: re.split(r"[/\\]", m.group(0))[-1], text)


def md(text: str) -> str:
    """Plain text as Markdown that renders as that text (no links, emphasis, HTML or code)."""
    text = scrub_paths(text).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return _MD_SPECIAL.sub(r"\\\1", text)


def _num(x: float) -> str:
    return f"{x:.2f}".rstrip("0").rstrip(".")


def _points(item: dict[str, Any]) -> str:
    if item.get("bonus_points"):
        return f"+{_num(item['points'])} bonus (of {_num(item['bonus_points'])})"
    return f"{_num(item['points'])} / {_num(item['max_points'])}"


def _hidden_outcome(item: dict[str, Any]) -> str:
    """A hidden scenario's result in words that carry none of its data."""
    details = item.get("details") or {}
    if details.get("own_work") is False:
        return "not scored: a graded piece uses practica's own navigation code"
    if details.get("steering") is False:
        return "not run: your node does not steer toward its goal yet (the checks say where)"
    if details.get("grader_error"):
        return "the grader could not run it (not your code's fault: tell your instructor)"
    outcome = _OUTCOMES.get(str(details.get("outcome")), "")
    if not outcome:
        return "not run" if item.get("status") == "todo" else "no result"
    if outcome == "reached the goal" and item.get("status") == "partial":
        outcome += ", with oscillation"
    return outcome


def _is_hidden(item: dict[str, Any]) -> bool:
    return ".hidden." in str(item.get("id", ""))


def render(name: str, report: dict[str, Any] | None, *, flagged: bool = False, error: str = "",
           titles: dict[str, str] | None = None) -> str:
    """The Markdown feedback of one submission (``report``: its JSON report; None with ``error``
    when it could not be graded). ``titles`` names the assignments (``assignment3`` -> its title)."""
    titles = titles or {}
    out = [f"# Feedback: {md(name)}", ""]
    if report is None:
        out += [f"This submission could not be graded: {md(error or 'no report')}. Ask your instructor.", ""]
    else:
        items: list[dict[str, Any]] = list(report.get("items") or [])
        bonus = sum(i["points"] for i in items if i.get("bonus_points") and not i.get("max_points"))
        out += [f"**Total: {_num(report['total'])} / {_num(report['max_total'])}**"
                + (f" (and {_num(bonus)} bonus points, counted apart)" if bonus else ""), ""]
        hidden_no = {i["id"]: n for n, i in enumerate(sorted((i for i in items if _is_hidden(i)),
                                                             key=lambda i: i["id"]), start=1)}
        for key in dict.fromkeys(i["assignment"] for i in items):
            sub = (report.get("assignments") or {}).get(key) or {}
            label = titles.get(key) or key
            out += [f"## {md(label)}: {_num(sub.get('points', 0))} / {_num(sub.get('max_points', 0))}", ""]
            for item in (i for i in items if i["assignment"] == key):
                status = str(item.get("status", ""))
                if item["id"] in hidden_no:
                    out.append(f"- **hidden scenario {hidden_no[item['id']]}**: {_points(item)}, "
                               f"{md(_hidden_outcome(item))}")
                    continue
                out.append(f"- **{md(str(item.get('title', item['id'])))}**: {_points(item)}, {md(status)}")
                for line in str(item.get("feedback") or "").splitlines():
                    line = line.strip().removeprefix("- ")  # each line is a bullet already
                    if line:
                        out.append(f"  - {md(line)}")
            out.append("")
    out += [f"Similarity: {REFERRED if flagged else 'nothing to report'}", ""]
    return "\n".join(out)


def write_feedback(folder: Path, name: str, report: dict[str, Any] | None, *, flagged: bool = False,
                   error: str = "") -> Path:
    """Write ``folder/<name>.md`` (``name`` is the gradebook's, already a safe file name)."""
    from practica.course import registry

    folder.mkdir(parents=True, exist_ok=True)
    titles = {a.key: (f"{a.key.replace('assignment', 'Assignment ')} ({a.title})" if a.key[-1:].isdigit()
                      else a.title) for a in registry.assignments()}
    path = folder / f"{name}.md"
    path.write_text(render(name, report, flagged=flagged, error=error, titles=titles), encoding="utf-8")
    return path


def batch_pass(gradebook: Path, submissions: Sequence[Any], rows: dict[str, dict[str, Any]], reports: Path,
               against: Path | None = None) -> similarity.Result:
    """After a batch: similarity (``similarity.csv``, ``similarity.html`` beside the gradebook, and
    each row's ``closest_match`` and ``similarity``), then one feedback file per submission.

    ``submissions`` are the batch's (``name``, ``path``); ``rows`` its gradebook rows by name,
    updated here. Only text is read: no student code runs in this pass.
    """
    files = similarity.code_files()
    docs = [similarity.Document(s.name, "submission", similarity.read_code(Path(s.path), files))
            for s in submissions]
    others = similarity.known_documents()
    if against is not None:
        others += similarity.earlier_documents(Path(against), files)
    result = similarity.compare(docs, others, similarity.template_texts())
    similarity.write_csv(gradebook.with_name("similarity.csv"), result)
    similarity.write_html(gradebook.with_name("similarity.html"), result)
    folder = feedback_dir(gradebook)
    for s in submissions:
        row = rows.get(s.name)
        if row is None:
            continue
        match, score = result.closest.get(s.name, ("", 0.0))
        row["closest_match"], row["similarity"] = match, round(score, 2)
        report_file = reports / f"{s.name}.json"
        report = None
        if not row.get("error") and report_file.is_file():
            report = json.loads(report_file.read_text(encoding="utf-8"))
        write_feedback(folder, s.name, report, flagged=result.flagged(s.name),
                       error=str(row.get("error") or ""))
    return result


__all__ = ["REFERRED", "batch_pass", "feedback_dir", "md", "render", "scrub_paths", "write_feedback"]
