"""What the Foxglove live view costs: mvsim_slam's speed with no client and with one client
subscribed to every channel, measured in the same run (CPU time of the simulator's process, as
bench/sim_speed.py measures; the client is another process, as the Foxglove app would be).

    .venv/bin/python bench/foxglove_cost.py [--seconds 20]

Target (issue 15): >= 50x real time with one client subscribed to everything.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import practica  # noqa: E402

CHUNK = 0.1
CLOCK = time.process_time  # CPU time of this process (all its threads, the server's included)


def rtf(ctx, seconds: float) -> float:
    n = max(5, int(round(seconds / CHUNK)))
    t0 = CLOCK()
    for _ in range(n):
        ctx.spin_for(CHUNK)
    return n * CHUNK / (CLOCK() - t0)


def watched_rtf(ctx, url: str, seconds: float) -> tuple[int, float]:
    """The real-time factor while one client process is subscribed to every channel of ``url``."""
    client = subprocess.Popen([sys.executable, str(ROOT / "tests" / "foxglove_client.py"), url,
                               "--subscribe-all", "--seconds", "3600"], stdout=subprocess.PIPE, text=True)
    try:
        os.set_blocking(client.stdout.fileno(), False)
        deadline, line = time.monotonic() + 60, ""
        while not line.startswith("subscribed") and time.monotonic() < deadline:
            ctx.spin_for(0.05)  # the bus runs while the client connects and subscribes
            line = client.stdout.readline() or line
        if not line.startswith("subscribed"):
            raise RuntimeError("the client did not subscribe within 60 s")
        ctx.spin_for(1.0)
        return int(line.split()[1]), rtf(ctx, seconds)
    finally:
        client.terminate()
        client.wait(timeout=10)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per figure")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    ctx = practica.connect("sim", world="mvsim_slam", seed=0)
    try:
        for v in ctx.sim.simulator.vehicles.values():
            v.set_twist(0.5, 0.2)
        ctx.spin_for(0.5)
        bare = rtf(ctx, args.seconds)
        bridge = ctx.foxglove(port=0)
        idle = rtf(ctx, args.seconds)
        channels, watched = watched_rtf(ctx, bridge.url, args.seconds)
        bridge.stop()
        uncapped = ctx.foxglove(port=0, max_rate_hz=None)
        _n, every = watched_rtf(ctx, uncapped.url, args.seconds)
    finally:
        ctx.shutdown()
    print("\nmvsim_slam, real-time factor (simulated s / CPU s of the simulator's process)")
    print(f"  no Foxglove server                      {bare:8.1f}x")
    print(f"  server, no client                       {idle:8.1f}x")
    print(f"  one client subscribed to all {channels:2d} channels {watched:8.1f}x   (at most 100 msgs/s per topic)")
    print(f"  the same, every message (max_rate_hz=None) {every:5.1f}x")
    print(f"\n  target: >= 50x with one client subscribed to everything: {'MET' if watched >= 50 else 'NOT MET'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
