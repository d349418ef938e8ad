"""The warm-up that setup runs: it reaches the compiled kernels without touching any run."""

from __future__ import annotations

import subprocess
import sys


def test_warm_up_leaves_the_hot_kernels_compiled():
    """In a fresh interpreter (nothing else has run a simulation), the warm-up alone leaves the
    kernels a physics step and a scan enter compiled (the controllers, friction, odometry and
    ray casting they call are compiled with them)."""
    code = (
        "from practica.sim import warmup, laser, fleet\n"
        "warmup.warm_up()\n"
        "kernels = [laser._scan_batch_kernel, fleet.fleet_pre_step, fleet.fleet_post_step]\n"
        "print([k.__name__ for k in kernels if not k.signatures])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout


def test_warm_up_as_setup_runs_it_exits_zero_and_says_so():
    out = subprocess.run([sys.executable, "-m", "practica.sim.warmup"], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0
    assert "kernels compiled and cached" in out.stdout
    assert "Traceback" not in out.stderr
