"""Assignment 2 (manually controlling the robot): are the answers there, and the screenshots?

The lab's Assignment 2 is free text ("send some motion commands, take some screenshots"), so a
program can only check that each question was answered and that the screenshots it asks for are
attached; the content is for the instructor to read. These are small points by design.

``answers.md`` is read as Markdown: each ``##``/``###`` heading opens a question. The student's
answer is what is under the heading and was *not* in the template: lines of the template's
section (the prompt; a copy ships in ``templates/assignment2_answers.md``, the rubric's
``assignment2.template`` can point elsewhere), HTML comments and placeholder lines
(``> your answer``, ``TODO``, ``...``) do not count. A question whose heading or prompt mentions a
screenshot (or a picture, a capture) needs at least one image link (``![...](file.png)`` or
``<img src=...>``) to a file that exists (relative to ``answers.md``; ``../../outputs/...`` works).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from practica.course import registry
from practica.course.registry import ItemSpec

from .items import GradeContext, Item, all_at_zero, item_of

HEADING = re.compile(r"^(#{2,4})\s+(.*?)\s*#*\s*$")
IMAGE_MD = re.compile(r"!\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
IMAGE_HTML = re.compile(r"<img\b[^>]*\bsrc\s*=\s*[\"']([^\"']+)[\"']", re.IGNORECASE)
COMMENT = re.compile(r"<!--.*?-->", re.DOTALL)
PLACEHOLDER = re.compile(
    r"^\s*(>\s*)*([-*]\s*)?([_*]+)?\s*(todo\b.*|your answer.*|write (your|the) answer.*|answer here.*|tu respuesta.*|"
    r"\.\.\.|…|\(answer\)|\[answer\]|tbd)\s*([_*]+)?\s*$", re.IGNORECASE)
ASKS_IMAGE = re.compile(r"screenshot|screen shot|captura|picture|\\bimages?\\b", re.IGNORECASE)


@dataclass
class Question:
    """One question of the answers file: its heading, the prompt and the student's text."""

    heading: str
    line: int
    level: int = 2
    prompt: str = ""
    answer: str = ""
    images: list[str] = field(default_factory=list)
    asks_image: bool = False

    @property
    def words(self) -> int:
        return len(re.findall(r"[\w'’-]+", self.answer))


def _norm(line: str) -> str:
    return " ".join(line.strip().lstrip(">").split()).lower()


def _sections(text: str) -> list[tuple[Question, list[str]]]:
    out: list[tuple[Question, list[str]]] = []
    in_code = False
    for lineno, raw in enumerate(text.splitlines(), start=1):
        if raw.strip().startswith("```"):
            in_code = not in_code
        m = None if in_code else HEADING.match(raw)
        if m:
            out.append((Question(heading=m.group(2), line=lineno, level=len(m.group(1))), []))
        elif out:
            out[-1][1].append(raw)
    return out


def parse_answers(text: str, template: str | None = None) -> list[Question]:
    """Split ``text`` into questions; separate the template's prompt from the student's answer."""
    prompts: dict[str, list[str]] = {}
    if template:
        for q, lines in _sections(template):
            prompts[_norm(q.heading)] = [ln for ln in COMMENT.sub("", "\n".join(lines)).splitlines()
                                         if ln.strip() and not PLACEHOLDER.match(ln)]
    sections = _sections(text)
    for q, lines in sections:
        body = "\n".join(lines)
        comments = [c[4:-3].strip() for c in COMMENT.findall(body)]
        body = COMMENT.sub("", body)
        prompt = prompts.get(_norm(q.heading), [])
        seen = {_norm(p) for p in prompt}
        answer = "\n".join(ln for ln in body.splitlines() if _norm(ln) not in seen)
        q.images = IMAGE_MD.findall(answer) + IMAGE_HTML.findall(answer)
        answer = IMAGE_MD.sub(" ", IMAGE_HTML.sub(" ", answer))
        q.answer = "\n".join(ln.strip().lstrip(">").strip() for ln in answer.splitlines()
                              if ln.strip() and not PLACEHOLDER.match(ln)).strip()
        q.prompt = "\n".join([*prompt, *comments]).strip()
        q.asks_image = bool(ASKS_IMAGE.search(q.heading) or ASKS_IMAGE.search(q.prompt))
    questions = [q for q, _ in sections]
    # a heading with nothing of its own, followed by deeper headings, only groups sub-questions
    return [q for i, q in enumerate(questions)
            if q.prompt or q.answer or q.images
            or not (i + 1 < len(questions) and questions[i + 1].level > q.level)]


DEFAULT_TEMPLATE = Path(__file__).with_name("templates") / "assignment2_answers.md"


def image_exists(ref: str, base: Path) -> bool:
    """A local image reference that resolves to a file under ``base`` (URLs: not verifiable)."""
    if re.match(r"^[a-z]+://", ref) or ref.startswith("data:"):
        return False
    try:
        path = (base / ref.split("#")[0].split("?")[0]).resolve()
    except OSError:
        return False
    return path.is_file()


# --------------------------------------------------------------------------------- grading
def _template_text(section: dict[str, Any], root: Path | None = None) -> str | None:
    """The blank answers file: the rubric's ``template`` (relative to the graded folder), else the
    bundled copy."""
    given = section.get("template")
    path = Path(given) if given else DEFAULT_TEMPLATE
    if given and not path.is_absolute():
        if root is None:
            path = DEFAULT_TEMPLATE  # declaring the columns, before any folder: the bundled prompt
        else:
            path = root / path
    return path.read_text(encoding="utf-8") if path.is_file() else None


def _question_items(questions: list[Question], section: dict[str, Any]) -> list[ItemSpec]:
    per, shot = float(section["points_per_answer"]), float(section["screenshot_points"])
    out = []
    for n, q in enumerate(questions, start=1):
        out.append(ItemSpec(registry.item_id("assignment2", f"q{n}"), f"Q{n} {q.heading}"[:70], per, check=n))
        if q.asks_image and shot > 0:
            out.append(ItemSpec(registry.item_id("assignment2", f"q{n}", "screenshot"), f"Q{n} screenshot(s)", shot,
                                check=n))
    return out


def items(section: dict[str, Any], _scenarios: list[Any]) -> list[ItemSpec]:
    """One item per question of the template (and one per screenshot it asks for)."""
    template = _template_text(section)
    return _question_items(parse_answers(template, template) if template else [], section)


def grade(ctx: GradeContext) -> list[Item]:
    """Each question answered (enough words that are not the prompt's), each screenshot asked for attached."""
    r = ctx.section
    key = ctx.assignment.key
    shot_pts, min_words = float(r["screenshot_points"]), int(r["min_words"])
    answers = ctx.root / r["answers"]
    if not answers.is_file():
        return all_at_zero(ctx.assignment, ctx.items, "missing",
                           f"{r['answers']} not found: write your answers (and link your screenshots) there")
    questions = parse_answers(answers.read_text(encoding="utf-8", errors="replace"), _template_text(r, ctx.root))
    if not questions:
        return all_at_zero(ctx.assignment, ctx.items, "fail",
                           f"{r['answers']} has no '## ...' question headings: keep the template's headings and "
                           "write each answer under its question")
    specs = {s.id: s for s in _question_items(questions, r)}  # the student's own headings (titles)
    out = []
    exts = tuple(e.lower() for e in r["image_extensions"])
    for n, q in enumerate(questions, start=1):
        words = q.words
        ok = words >= min_words
        spec = specs[registry.item_id(key, f"q{n}")]
        out.append(item_of(spec, key, spec.points if ok else 0.0, "pass" if ok else ("todo" if words == 0 else "fail"),
                           f"answered ({words} words)" if ok else
                           (f"not answered yet (line {q.line} of {r['answers']}): write your answer under the heading"
                            if words == 0 else
                            f"only {words} words: explain what you did and what you saw in at least {min_words} "
                            "words")))
        if q.asks_image and shot_pts > 0:
            local = [i for i in q.images if image_exists(i, answers.parent)]
            bad_ext = [i for i in local if not i.lower().endswith(exts)]
            missing = [i for i in q.images if i not in local]
            good = [i for i in local if i not in bad_ext]
            if good:
                fb, st = f"{len(good)} image(s) attached: {', '.join(good)}", "pass"
            elif missing:
                fb, st = (f"image link(s) {', '.join(missing)} point to no file next to {r['answers']}: "
                          "put the files in assignments/assignment2/ and link them with a relative path"), "fail"
            elif bad_ext:
                fb, st = f"{', '.join(bad_ext)}: not an image ({', '.join(exts)})", "fail"
            else:
                fb, st = ("this question asks for screenshots: link them under your answer, e.g. "
                          "![the crash](../../outputs/02_crash.png), or copy them next to answers.md"), "todo"
            shot = specs[registry.item_id(key, f"q{n}", "screenshot")]
            out.append(item_of(shot, key, shot_pts if good else 0.0, st, fb))
    return out


__all__ = ["DEFAULT_TEMPLATE", "Question", "grade", "image_exists", "items", "parse_answers"]
