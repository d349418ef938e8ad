"""A real IPython kernel driven through ``jupyter_client``, as JupyterLab drives it: run code,
read its output while it runs, send widget comm messages (a click) to it mid-cell, interrupt or
restart it. The kernel is a *watched* one (``PRACTICA_LIVE=1``): widgets are shown, runs paced."""

from __future__ import annotations

import json
import os
import queue
import time
from typing import Any

from .conftest import REPO_ROOT as ROOT


class KernelSession:
    def __init__(self, env_extra: dict[str, str] | None = None):
        from jupyter_client.manager import KernelManager

        env = dict(os.environ)
        for key in ("PYTEST_CURRENT_TEST", "CI"):  # the kernel is a student's: watched
            env.pop(key, None)
        env.update({"PRACTICA_LIVE": "1", "PRACTICA_BACKEND": "sim", **(env_extra or {})})
        self.km = KernelManager(kernel_name="python3")
        self.km.start_kernel(env=env, cwd=str(ROOT))
        self.kc = self.km.client()
        self.kc.start_channels()
        self.kc.wait_for_ready(timeout=120)
        self.seen: list[dict] = []  # every iopub message read so far

    # --- running code --------------------------------------------------------------------------
    def start(self, code: str) -> str:
        return self.kc.execute(code)

    def _next(self, timeout: float) -> dict | None:
        try:
            msg = self.kc.get_iopub_msg(timeout=timeout)
        except queue.Empty:
            return None
        self.seen.append(msg)
        return msg

    def wait(self, msg_id: str, timeout: float = 180.0) -> str:
        """Until the cell ``msg_id`` is done; its stdout. An error in the cell fails the test."""
        deadline = time.monotonic() + timeout
        out: list[str] = []
        error = None
        while time.monotonic() < deadline:
            msg = self._next(1.0)
            if msg is None or msg["parent_header"].get("msg_id") != msg_id:
                continue
            kind, content = msg["msg_type"], msg["content"]
            if kind == "stream":
                out.append(content["text"])
            elif kind == "error":
                error = content
            elif kind == "status" and content["execution_state"] == "idle":
                if error is not None:
                    raise AssertionError(f"{error['ename']}: {error['evalue']}\n" + "".join(out))
                return "".join(out)
        raise AssertionError(f"the cell did not finish within {timeout:.0f} s:\n" + "".join(out))

    def run(self, code: str, timeout: float = 180.0) -> str:
        return self.wait(self.start(code), timeout)

    def value(self, code: str, timeout: float = 60.0) -> Any:
        """Evaluate ``code`` in the kernel; its value through JSON."""
        text = self.run(f"import json as _json\nprint('<<' + _json.dumps({code}) + '>>')", timeout)
        return json.loads(text[text.index("<<") + 2: text.rindex(">>")])

    def wait_for_output(self, msg_id: str, marker: str, timeout: float = 120.0) -> None:
        """Until the running cell ``msg_id`` prints ``marker``."""
        deadline = time.monotonic() + timeout
        text = ""
        while time.monotonic() < deadline:
            msg = self._next(1.0)
            if msg is None or msg["parent_header"].get("msg_id") != msg_id:
                continue
            if msg["msg_type"] == "stream":
                text += msg["content"]["text"]
                if marker in text:
                    return
            if msg["msg_type"] == "error":
                raise AssertionError(f"{msg['content']['ename']}: {msg['content']['evalue']}")
        raise AssertionError(f"{marker!r} not printed within {timeout:.0f} s: {text!r}")

    # --- what JupyterLab sends when a widget is used ---------------------------------------------
    def comm(self, comm_id: str, data: dict) -> None:
        msg = self.kc.session.msg("comm_msg", {"comm_id": comm_id, "data": data})
        self.kc.shell_channel.send(msg)

    def set_value(self, comm_id: str, **state: Any) -> None:
        self.comm(comm_id, {"method": "update", "state": state, "buffer_paths": []})

    def click(self, comm_id: str) -> None:
        self.comm(comm_id, {"method": "custom", "content": {"event": "click"}})

    # --- what the kernel sent ------------------------------------------------------------------
    def display_updates(self) -> list[dict]:
        """The data of every ``update_display_data`` seen so far (read pending messages first)."""
        while self._next(0.5) is not None:
            pass
        return [m["content"]["data"] for m in self.seen if m["msg_type"] == "update_display_data"]

    def close(self) -> None:
        try:
            self.kc.stop_channels()
        finally:
            if self.km.is_alive():
                self.km.shutdown_kernel(now=True)
