#!/usr/bin/env sh
# `make test`'s release stage: build the student release into a temporary folder and run ITS
# notebooks 00-05 under nbval with a Python that imports practica from the release tree and cannot
# import practica_instructor (what a student who cloned the release gets).
#
# The Python is a tiny venv (no pip, nothing installed) whose one .pth file puts the release root
# first and the main venv's site-packages after it, for the dependencies. A .pth *path* line adds
# a directory without processing the .pth files inside it, so the main venv's editable finder
# (which maps practica and practica_instructor to this repository) never runs there.
# The simulator's compiled numba kernels are copied beside the release's sources (their cache is
# keyed by the source file's stamp, which the copy keeps), so the release does not recompile them.
#
# Usage: scripts/test_release.sh [VENV]   (VENV: the instructor's venv, default .venv)
set -eu
cd "$(dirname "$0")/.."
venv=${1:-.venv}
[ -d practica_instructor ] || { echo "test_release: not the instructor's edition (no practica_instructor/): nothing to do"; exit 0; }
work=$(mktemp -d "${TMPDIR:-/tmp}/practica-release-test.XXXXXX")
trap 'rm -rf "$work"' EXIT INT TERM
release="$work/release"
"$venv/bin/practica" release "$release"
(cd practica && find . -path '*/__pycache__/*' \( -name '*.nbi' -o -name '*.nbc' \) -exec sh -c \
  'for f; do mkdir -p "$0/${f%/*}" && cp -p "$f" "$0/$f"; done' "$release/practica" {} +)
"$venv/bin/python" -m venv --without-pip "$work/py"
deps=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
site=$("$work/py/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
printf '%s\n%s\n' "$release" "$deps" > "$site/practica_release.pth"
py="$work/py/bin/python"
cd "$release"   # from here on nothing of this repository is on the path
"$py" - "$release" <<'EOF'
import importlib.util, sys
from pathlib import Path
import practica
assert Path(practica.__file__).resolve().is_relative_to(Path(sys.argv[1]).resolve()), practica.__file__
assert importlib.util.find_spec("practica_instructor") is None, "practica_instructor is importable"
import practica.nav.fields as fields
assert not hasattr(fields, "attractive_force"), "the library still ships the answer"
print("test_release: practica from", Path(practica.__file__).parent, "- practica_instructor: absent")
EOF
"$py" -m pytest -q -p no:cacheprovider --nbval-lax --nbval-current-env notebooks/0[0-5]_*.ipynb
