#!/bin/sh
# Install what the JupyterHub test (tests/deploy/test_jupyterhub.py) and deploy/jupyterhub/ need
# from Debian: node and npm (configurable-http-proxy comes from npm), the system Python's venv
# module (the students' venv is made from /usr/bin/python3, which every user can run) and
# useradd/chpasswd (real student accounts). PAM is in every Debian base system (pamela, the hub's
# PAM binding, loads libpam.so.0). Idempotent; needs root (or sudo).
set -eu
need=""
command -v npm >/dev/null 2>&1 || need="$need nodejs npm"
# (Debian's python3 imports ensurepip even without python3-venv; only the package makes venv work)
dpkg-query -W -f='${Status}' python3-venv 2>/dev/null | grep -q "ok installed" || need="$need python3-venv"
command -v useradd >/dev/null 2>&1 && command -v chpasswd >/dev/null 2>&1 || need="$need passwd"
if [ -z "$need" ]; then
    echo "hub: node $(node --version), npm $(npm --version), python3-venv and passwd already installed"
    exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
# shellcheck disable=SC2086
$SUDO apt-get install -y -q --no-install-recommends $need
echo "installed:$need"
