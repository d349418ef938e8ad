#!/bin/sh
# Install what the grader's sandbox needs from Debian: bubblewrap (bwrap), which runs student code
# in its own namespaces (read-only environment, no network, its own PID namespace). Idempotent:
# does nothing when bwrap already works. Needs root (or sudo). Without it `practica grade` still
# runs, with hard resource limits only, and says `isolation: none` in its report.
set -eu
if command -v bwrap >/dev/null 2>&1 && bwrap --ro-bind / / --unshare-all --die-with-parent true 2>/dev/null; then
    echo "bubblewrap already installed: $(bwrap --version)"
    exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends bubblewrap
if ! bwrap --ro-bind / / --unshare-all --die-with-parent true; then
    echo "warning: bwrap is installed but cannot create namespaces here (a container without user" >&2
    echo "namespaces?); practica grade will report isolation: none" >&2
fi
echo "installed: $(bwrap --version)"
