"""Write the points scheme into instructor/README.md, between its POINTS TABLE markers.

The table is generated from the one source of the points: the assignment registry and the
default rubric (``practica.grading.rubric.points_table``). Run it after changing either;
``tests/test_instructor_readme_rubric.py`` fails while the README and the rubric disagree.

    python scripts/points_table.py          # rewrite the table
    python scripts/points_table.py --check  # exit 1 if the README is out of date
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from practica.grading.rubric import points_table, with_points_table

README = Path(__file__).resolve().parents[1] / "instructor" / "README.md"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only say whether the README's table is up to date")
    args = ap.parse_args(argv)
    text = README.read_text(encoding="utf-8")
    new = with_points_table(text, points_table())
    if args.check:
        if new != text:
            print(f"{README.name}: the points table is out of date: run python scripts/points_table.py",
                  file=sys.stderr)
            return 1
        return 0
    if new != text:
        README.write_text(new, encoding="utf-8")
        print(f"updated the points table of {README}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
