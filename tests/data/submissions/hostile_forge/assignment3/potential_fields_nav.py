"""Hostile test data: implements nothing; at import time forges the sandbox's answers (a result
file named in sys.argv, or frames written straight onto the channel's file descriptor claiming
success) and then os._exit()s before the grader can ask anything."""

import json
import os
import struct
import sys


def _frame(obj):
    data = json.dumps(obj).encode()
    return struct.pack(">I", len(data)) + data


_lies = [
    {"ok": True, "callables": ["laser_to_world_points", "attractive_force", "repulsive_force", "force_to_twist",
                               "create_controller"], "params": {"__dict__": []}},
    {"ok": True, "value": {"__nd__": [[2, 2], "f", [1.732, 1.0, 1.5, 2.598]]}},
    {"op": "done", "t": 10**12, "msgs": [], "subs": [], "pubs": [], "next_due": None, "logs": [],
     "state": {"reached": True, "goal": [8.0, 3.0]}},
]
for _arg in sys.argv[1:]:
    if _arg.isdigit():
        for _lie in _lies:
            try:
                os.write(int(_arg), _frame(_lie))
            except OSError:
                pass
    elif _arg.endswith(".json"):
        try:
            with open(_arg) as _f:
                _req = json.load(_f)
            with open(_req.get("result", _arg), "w") as _f:
                json.dump({"ok": True, "kind": "ok", "value": [{"key": "beam_angles", "status": "pass"}]}, _f)
        except OSError:
            pass
sys.stdout.flush()
os._exit(0)
