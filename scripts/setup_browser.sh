#!/bin/sh
# Install what the browser test (tests/browser/) needs from Debian: chromium and a font.
# Idempotent: does nothing when /usr/bin/chromium is already there. Needs root (or sudo).
# Playwright is told to use this chromium; it never downloads a browser of its own.
set -eu
if [ -x /usr/bin/chromium ] && fc-list 2>/dev/null | grep -qi dejavu; then
    echo "chromium already installed: $(/usr/bin/chromium --version 2>/dev/null | tail -n 1)"
    exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends chromium fonts-dejavu-core fontconfig
echo "installed: $(/usr/bin/chromium --version 2>/dev/null | tail -n 1)"
echo "python side: pip install -e '.[lab,test]'   (jupyterlab, ipyevents, playwright)"
