#!/usr/bin/env bash
# Set up practica's ROS 1 backend: Debian's rospy + rosmaster + message packages, and a venv
# (.venv-ros1 at the repo root) that sees them.
#
# Why a separate venv: ROS 1 and ROS 2 message modules share names (geometry_msgs, ...), so one
# interpreter cannot import both. Debian builds rospy for its own /usr/bin/python3, so the venv
# is made from that interpreter with --system-site-packages.
#
# Idempotent: installs only missing packages (one apt-get update), reuses an existing venv.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv-ros1"
PY=/usr/bin/python3
PKGS=(
    python3-rospy python3-rosmaster python3-rosgraph python3-rosnode
    python3-std-msgs python3-geometry-msgs python3-sensor-msgs python3-nav-msgs
    python3-visualization-msgs python3-tf2-msgs python3-rosgraph-msgs python3-venv
    python3-netifaces  # rospy needs it to resolve ROS_HOSTNAME (e.g. localhost)
)

missing=()
for p in "${PKGS[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$p")
    fi
done

if ((${#missing[@]})); then
    if [[ $(id -u) -eq 0 ]]; then
        SUDO=()
    elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
        SUDO=(sudo)
    else
        echo "setup_ros1.sh: missing Debian packages and no root/sudo. Run as root:" >&2
        echo "  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y ${missing[*]}" >&2
        exit 1
    fi
    echo "installing: ${missing[*]}"
    "${SUDO[@]}" apt-get update -q
    "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
else
    echo "Debian ROS 1 packages: all present"
fi

if [[ ! -x "$VENV/bin/python" ]]; then
    echo "creating $VENV from $PY"
    "$PY" -m venv --system-site-packages "$VENV"
fi
"$VENV/bin/python" -m pip install -q --disable-pip-version-check -e "$ROOT[test,record,viewer]"
"$VENV/bin/python" -m practica.sim.warmup  # numba kernels compiled now, not in the first test
"$VENV/bin/python" -m practica.nav.clearance_kernel  # and the run metrics' clearance

"$VENV/bin/python" - <<'EOF'
import rospy, rosgraph, geometry_msgs.msg, sensor_msgs.msg, nav_msgs.msg  # noqa: F401
import std_msgs.msg, tf2_msgs.msg, visualization_msgs.msg, rosgraph_msgs.msg  # noqa: F401
import netifaces  # noqa: F401  (rospy resolves ROS_HOSTNAME with it)
import practica.backends.ros1  # noqa: F401
print("ROS 1 backend ready: rospy", rospy.__file__)
EOF
command -v rosmaster >/dev/null || { echo "rosmaster not on PATH" >&2; exit 1; }
echo "run the tests with: $VENV/bin/pytest tests/ros1"
