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


__all__ = ["DEFAULT_TEMPLATE", "Question", "image_exists", "parse_answers"]
