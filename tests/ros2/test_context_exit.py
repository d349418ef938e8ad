"""Context lifetime across real processes: scripts that never call shutdown(), notebook kernels
that re-run their connect cell and get restarted (the kernel is a real ipykernel started by
jupyter_client, as JupyterLab and nbval start it)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time

import pytest

import practica.node as pn

pytestmark = pytest.mark.ros2


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "PYTHONFAULTHANDLER": "0"})


@pytest.mark.parametrize("how", ["default", "unreferenced", "two contexts"])
def test_a_script_that_starts_spinning_and_exits_without_shutdown_exits_cleanly(how):
    make = {
        "default": "ctx = practica.connect('ros2')",
        "unreferenced": "ctx = practica.Context('ros2')",
        "two contexts": "other = practica.Context('ros2'); other.start(); ctx = practica.connect('ros2')",
    }[how]
    out = _run(f"""
        import practica
        from practica.msgs import Twist
        {make}
        node = ctx.create_node('exits_without_shutdown')
        pub = node.create_publisher(Twist, 'cmd_vel', 10)
        node.create_timer(0.01, lambda: pub.publish(Twist()))
        ctx.start()
        ctx.spin_for(0.3)
        {"del ctx, node, pub" if how == "unreferenced" else ""}
        print('leaving', flush=True)
    """)
    assert "leaving" in out.stdout, out.stderr[-3000:]
    assert "terminate called" not in out.stderr and out.returncode == 0, (out.returncode, out.stderr[-3000:])


def test_sim_backend_spinning_in_the_background_exits_cleanly_too():
    out = _run("""
        import practica
        ctx = practica.connect('sim', world='mvsim_slam', seed=0)
        ctx.start(realtime_factor=5.0)
        ctx.spin_for(0.2)
        print('leaving', flush=True)
    """)
    assert "leaving" in out.stdout and out.returncode == 0, out.stderr[-3000:]


def _count(observer: pn.Context, name: str) -> int:
    return observer.backend.get_node_names_and_namespaces().count((name, "/"))


def _execute(kc, code: str, timeout: float = 60.0) -> None:
    reply = kc.execute_interactive(textwrap.dedent(code), timeout=timeout, store_history=False,
                                   output_hook=lambda msg: None)
    content = reply["content"]
    assert content["status"] == "ok", f"{content.get('ename')}: {content.get('evalue')}"


def test_notebook_kernel_reconnects_replace_nodes_and_a_restart_stops_everything():
    jupyter_client = pytest.importorskip("jupyter_client")
    observer = pn.Context("ros2")
    km = jupyter_client.KernelManager(kernel_name="python3")
    km.start_kernel(env={**os.environ})
    kc = km.client()
    kc.start_channels()
    try:
        kc.wait_for_ready(timeout=60)
        connect_cell = """
            import practica
            from practica.msgs import Twist
            ctx = practica.connect('ros2')
            node = ctx.create_node('kernel_driver')
            pub = node.create_publisher(Twist, '/cmd_vel', 10)
            node.create_timer(0.05, lambda: pub.publish(Twist()))
            ctx.start()
        """
        for run in range(3):  # the student re-runs the connect cell
            _execute(kc, connect_cell)
            assert observer.spin_until(lambda: _count(observer, "kernel_driver") >= 1, 15.0), run
            # the old context's node leaves the graph: exactly one /kernel_driver remains
            assert observer.spin_until(lambda: _count(observer, "kernel_driver") == 1, 15.0), run
        _execute(kc, "import threading; n = sum(t.name == 'practica-ros2-spin' for t in threading.enumerate());"
                     " assert n == 1, n")

        process = km.provisioner.process
        km.restart_kernel(now=False)  # JupyterLab's "Restart Kernel": shutdown_request, then a new one
        deadline = time.monotonic() + 30
        while process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert process.poll() == 0, f"the old kernel exited with {process.poll()} (-6: abort)"
        # A clean exit announces the participant's end; should that one datagram be lost on a loaded
        # machine, the peers drop it when its lease runs out (Fast DDS's default lease: 20 s). Either
        # way the dead kernel's node must leave the graph: wait well past the lease (a run under a
        # load of 5 missed it at 30 s, twice), not just the usual case.
        assert observer.spin_until(lambda: _count(observer, "kernel_driver") == 0, 60.0)
        kc.wait_for_ready(timeout=60)
        _execute(kc, connect_cell)  # the new kernel connects as the first one did
        assert observer.spin_until(lambda: _count(observer, "kernel_driver") == 1, 15.0)
    finally:
        kc.stop_channels()
        km.shutdown_kernel(now=False)
        observer.shutdown()
