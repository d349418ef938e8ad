"""Build notebooks 04 and 05 (outputs stripped) from the cells below.

    python notebooks/_build_45.py

Never edit the .ipynb files by hand. Both must run top to bottom unattended in well under a
minute (``pytest --nbval-lax notebooks/04_improving_potential_fields.ipynb
notebooks/05_other_worlds.ipynb``): every run is on the built-in simulator in simulated time, on
scenarios and worlds picked because they take seconds, and every check is an ``assert``.
Nothing is cached on disk; results are memoised in the kernel only.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent
KERNEL = {"display_name": "Python 3", "language": "python", "name": "python3"}

# shared by both notebooks: project root, and the student's controller if it is implemented
COMMON = r'''
import math
import os
import time
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import logging

warnings.simplefilter("ignore")          # world-loading notes (3D meshes, cameras) are not the point here
QUIET = True                             # False: show the controllers' [INFO] lines (new goal, stall, ...)
logging.disable(logging.INFO if QUIET else logging.NOTSET)
%matplotlib inline

from practica.nav.runner import load_controller, run_scenario, scenario_world
from practica.nav.scenario import Scenario, bundled_scenarios, load_scenario
from practica.viz.mapview import draw_world

ROOT = next(p for p in [Path.cwd(), *Path.cwd().parents] if (p / "assignments").is_dir())
# Your file, or the instructor's solution with PRACTICA_USE_REFERENCE=1 (as in notebook 03)
USE_REFERENCE = os.environ.get("PRACTICA_USE_REFERENCE") == "1" and (ROOT / "instructor").is_dir()
STUDENT_FILE = ROOT / ("instructor/solutions" if USE_REFERENCE else "assignments") / "assignment3" / "potential_fields_nav.py"


def implemented(path: Path) -> bool:
    """True when the four pure pieces of Assignment 3 run (no NotImplementedError left)."""
    try:
        m = load_controller(path)
        m.attractive_force(np.zeros(2), np.array([1.0, 0.0]), 1.0, 1.0)
        m.repulsive_force(np.zeros(2), np.array([[1.0, 0.0]]), 1.0, 2.0)
        m.force_to_twist(np.array([1.0, 0.0]), 0.0, 1.0, 1.0)
        return True
    except NotImplementedError:
        return False
    except Exception as exc:  # noqa: BLE001 - a bug in the student's file: say so, carry on without it
        print(f"your controller raised {type(exc).__name__}: {exc}; leaving it out")
        return False


STUDENT = implemented(STUDENT_FILE) if STUDENT_FILE.is_file() else False
print("your controller:", STUDENT_FILE.relative_to(ROOT) if STUDENT else "not implemented yet (left out)")
'''


def md(text: str):
    return new_markdown_cell(text.strip("\n"))


def code(text: str):
    return new_code_cell(text.strip("\n"))


# ---------------------------------------------------------------------------------------- 04
def nb04() -> nbformat.NotebookNode:
    cells = [
        md(r"""
# 04 · Improving potential fields: where the textbook method fails, and how to fix it

In notebook 03 you wrote the textbook potential-fields node: quadratic-then-conic attraction,
FIRAS repulsion per obstacle, the total force turned into `(v, ω)`. It drives through open rooms
and past pillars. Here we run it on **scenarios built to break it** (the suite in
`practica/scenarios/`, the same one `practica grade` uses) and look at the three classic
failures (Koren & Borenstein, ICRA 1991):

1. **Local minima**: a U-shaped obstacle between the robot and the goal (`u_trap`);
2. **Goals non-reachable with obstacles nearby (GNRON)**: a goal within the influence distance of
   a pillar or a wall (`goal_near_pillar`, `goal_near_wall`);
3. **Oscillation in narrow passages**: walls on both sides within the influence distance
   (`funnel_corridor`).

Then we read how `practica.nav.improved` fixes each one, and compare the textbook controller
(`practica.nav.naive`), the improved one, and **yours**, on the whole suite.

Every run is on the built-in simulator, in simulated time, so each takes a second or two.
"""),
        code(COMMON + r'''
_runs: dict = {}


def run(controller: str, scenario: str):
    """Run (once per kernel) a controller module/file on a bundled scenario; the RunResult."""
    key = (str(controller), scenario)
    if key not in _runs:
        _runs[key] = run_scenario(controller, load_scenario(next(p for p in bundled_scenarios() if p.stem == scenario)))
    return _runs[key]


def show(ax, scenario: str, results: dict, title: str = ""):
    """The scenario's world, the start, the goal and one trajectory per controller."""
    sc = load_scenario(next(p for p in bundled_scenarios() if p.stem == scenario))
    draw_world(ax, scenario_world(sc), vehicles=False)
    for label, r in results.items():
        ax.plot(r.trajectory[:, 1], r.trajectory[:, 2], lw=2, label=f"{label}: {r.outcome}")
    ax.plot(*sc.start[:2], "o", color="tab:green", ms=8)
    ax.plot(*sc.goal, "*", color="gold", ms=16, mec="k")
    ax.set_title(title or scenario)
    ax.legend(loc="lower left", fontsize=8)


NAIVE, IMPROVED = "practica.nav.naive", "practica.nav.improved"
print("scenarios in the suite:", ", ".join(p.stem for p in bundled_scenarios()))
'''),
        md(r"""
## 1 · Failure: the local minimum (`u_trap`)

A U open towards the robot, the goal behind its bottom. Inside the U, the pull of the goal
points into the bottom wall and the walls push back: the forces cancel at a point where the
total potential has a **local minimum**. A purely reactive field has no memory, so once there,
nothing moves it: the robot parks (or, with a slightly different gain, grinds against the wall).
"""),
        code(r'''
naive_u = run(NAIVE, "u_trap")
print(f"naive on u_trap: {naive_u.outcome} at t = {naive_u.time:.1f} s, {naive_u.final_distance:.1f} m from the goal")
fig, ax = plt.subplots(figsize=(6, 4.5))
show(ax, "u_trap", {"naive": naive_u})
assert naive_u.outcome != "success"     # the textbook field does not get out
'''),
        md(r"""
## 2 · Failure: a goal next to an obstacle (GNRON)

The goal is 1.15 m from a pillar's centre, inside its influence distance `Q*`. Along the line
to the goal the attraction **weakens** as the robot approaches (it is quadratic near the goal:
`|F_att| = k d`), while the repulsion of the pillar **grows** (`~ 1/D^3`). They balance *before*
the goal. The plot below is the force along that line for the textbook field and for Ge & Cui's
goal-distance-weighted repulsion (`w = (min(d, s)/s)^n`), which fades as the goal nears.
"""),
        code(r'''
from practica.nav import fields

goal, pillar = np.array([8.0, 0.0]), np.array([[8.85, 0.0]])   # the pillar's near face, 0.85 m beyond the goal
k_att, d_star, k_rep, Q, r = 1.0, 2.0, 0.5, 1.2, 0.55
xs = np.linspace(5.0, 8.0, 301)
plain = [fields.attractive_force((x, 0), goal, k_att, d_star)[0] + fields.repulsive_force((x, 0), pillar, k_rep, Q, r)[0]
         for x in xs]
weighted = [fields.attractive_force((x, 0), goal, k_att, d_star)[0]
            + fields.goal_weighted_repulsive_force((x, 0), pillar, goal, k_rep, Q, r, n=2.0, goal_scale=1.5)[0]
            for x in xs]
stall = xs[np.argmax(np.array(plain) <= 0)]
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(xs, plain, label="attraction + FIRAS")
ax.plot(xs, weighted, label="attraction + goal-weighted FIRAS")
ax.axhline(0, color="k", lw=0.8)
ax.axvline(goal[0], color="gold", ls="--", label="goal")
ax.axvline(stall, color="tab:red", ls=":", label=f"textbook field stops here ({goal[0] - stall:.2f} m short)")
ax.set_xlabel("x along the line to the goal [m]")
ax.set_ylabel("force along x")
ax.legend(fontsize=8)
assert 0 < goal[0] - stall < 1.0 and min(weighted[:-1]) > 0   # weighted: it pushes all the way to the goal
'''),
        code(r'''
naive_g = run(NAIVE, "goal_near_pillar")
print(f"naive on goal_near_pillar: {naive_g.outcome}, {naive_g.final_distance:.2f} m from the goal "
      f"(tolerance {load_scenario(next(p for p in bundled_scenarios() if p.stem == 'goal_near_pillar')).tolerance} m), "
      f"{naive_g.omega_sign_changes} omega sign changes")
'''),
        md(r"""
## 3 · Failure: oscillation in a narrow corridor (`funnel_corridor`)

With both walls inside `Q*`, a small offset from the centre line makes the nearer wall push much
harder (`1/D^3`), the robot overcorrects, the other wall pushes back... The heading weaves. The
metric that shows it is the number of **sign changes of the commanded ω**; the heading over time
shows it too.
"""),
        code(r'''
naive_f = run(NAIVE, "funnel_corridor")
print(f"naive on funnel_corridor: {naive_f.outcome}, {naive_f.omega_sign_changes} omega sign changes")
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4))
show(ax1, "funnel_corridor", {"naive": naive_f})
ax2.plot(naive_f.trajectory[:, 0], np.degrees(naive_f.trajectory[:, 3]), label="naive")
ax2.set_xlabel("t [s]")
ax2.set_ylabel("heading [deg]")
ax2.legend()
assert naive_f.omega_sign_changes > 40
'''),
        md(r"""
## 4 · The improvements (`practica/nav/improved.py`; read its docstring for the maths)

| failure | fix | idea |
|---|---|---|
| GNRON | **goal-distance-weighted repulsion** (Ge & Cui 2000) | `U_rep = U_FIRAS · w(q)`, `w = (min(d, s)/s)^n`: repulsion fades within `s` of the goal, so the goal is the minimum of the total potential again. Its gradient has a second term pulling *towards* the goal. |
| local minima | **stall detection + escape by boundary following** (Bug2 / TangentBug) | if the distance to the goal has not improved by `progress` in `stall_time`, follow the obstacle's boundary (a vortex field at a fixed clearance) on the side with the shorter detour; leave when closer to the goal than at the stall and the way is free. Deterministic, and each escape ends nearer the goal, so it cannot cycle. |
| oscillation | **damping** | a first-order low-pass on ω (`tau_w`), a dead band on the heading error, hysteresis on the turn direction when the force points behind; and repulsion that *steers* more than it *brakes* (`brake_share`), with a clearance-based speed limit for safety. |

Plus two perception fixes: the clearance is measured to the chassis *polygon* (not a circle
around it, which makes a 2 m corridor look like 1.3 m), and recently seen points that left the
laser's field of view are remembered for `memory_time` seconds.

The same three scenarios with the improved controller:
"""),
        code(r'''
fig, axs = plt.subplots(1, 3, figsize=(16, 4.5))
for ax, (sc, naive_r) in zip(axs, [("u_trap", naive_u), ("goal_near_pillar", naive_g), ("funnel_corridor", naive_f)]):
    show(ax, sc, {"naive": naive_r, "improved": run(IMPROVED, sc)})
plt.tight_layout()
for sc in ("u_trap", "goal_near_pillar", "funnel_corridor"):
    r = run(IMPROVED, sc)
    print(f"improved on {sc:17s}: {r.outcome:8s} t = {r.time:5.1f} s, {r.omega_sign_changes:3d} omega sign changes, "
          f"stalls detected: {r.stalls}")
'''),
        md(r"""
## 5 · The whole suite: textbook vs improved vs yours

`outcome` (success within the tolerance, collision, timeout), time to the goal, path length over
the straight line, minimum clearance (chassis to the nearest obstacle), omega sign changes, and
the BARN score (Perille et al. 2020): `success × t_opt / clip(t, 2 t_opt, 8 t_opt)` with
`t_opt` the straight line at 1 m/s, so 0.5 is the best a run can score. Your controller is in the
table only once its four pieces are implemented (notebook 03).

The table runs the nine scenarios above (a few seconds each); the suite has more (a forest, a
run on the `mvsim_slam` map): `practica nav suite` runs them all from a terminal.
"""),
        code(r'''
controllers = {"naive": NAIVE, "improved": IMPROVED}
if STUDENT:
    controllers["yours"] = str(STUDENT_FILE)


def barn(r) -> float:
    t_opt = r.straight_line / 1.0
    return (t_opt / min(max(r.time, 2 * t_opt), 8 * t_opt)) if r.outcome == "success" else 0.0


TABLE = ["open_field", "door_centred", "pillar_offset", "corridor_pillar", "goal_near_pillar", "goal_near_wall",
         "funnel_corridor", "pillar_gap", "u_trap"]
TABLE = [name for name in TABLE if any(p.stem == name for p in bundled_scenarios())]
t0 = time.perf_counter()
rows = []
for name in TABLE:
    for label, ctrl in controllers.items():
        r = run(ctrl, name)
        rows.append((name, label, r.outcome, r.time, r.path_ratio, r.min_clearance, r.omega_sign_changes, barn(r)))
print(f"{'scenario':18s} {'controller':10s} {'outcome':9s} {'time':>6s} {'path':>5s} {'clear':>6s} {'osc':>4s} {'BARN':>5s}")
for sc, label, outcome, t, ratio, clear, osc, score in rows:
    clear_txt = f"{clear:6.2f}" if math.isfinite(clear) else "   n/a"
    print(f"{sc:18s} {label:10s} {outcome:9s} {t:6.1f} {ratio:5.2f} {clear_txt} {osc:4d} {score:5.2f}")
print(f"\n({time.perf_counter() - t0:.1f} s of wall time for the runs not already done above)")
success = {label: sum(1 for row in rows if row[1] == label and row[2] == "success") for label in controllers}
print("successes:", success, "of", len(TABLE))
assert success["improved"] > success["naive"]
'''),
        md(r"""
## 6 · Your turn

- Which of the improvements would your node need first to pass `u_trap`? `goal_near_wall`?
  Add one of them to `assignments/assignment3/potential_fields_nav.py` (keep the four pure pieces
  and their signatures: the checks call them), re-run this notebook, and watch your row.
- The grader (`practica grade assignments`) gives **bonus points** for each of the hard scenarios
  your node solves, on top of full marks for the ones the textbook field must solve.
- Tune: what happens to `funnel_corridor` with `tau_w = 0` in the improved controller?
  (`run_scenario(IMPROVED, load_scenario(...), params={"tau_w": 0.0})`)
"""),
    ]
    return _notebook(cells)


# ---------------------------------------------------------------------------------------- 05
def nb05() -> nbformat.NotebookNode:
    cells = [
        md(r"""
# 05 · Other worlds, and several robots at once

A node that only works in the world it was tuned in is not much of a node. Here the controller
runs in **other MVSim demo worlds** (the lab's own `demo_1robot`, the `mvsim_slam` tutorial map)
and then on **two robots at once** in `demo_2robots`, where each robot's topics live under its
name (`/r1/laser1`, `/r2/cmd_vel`, ...) and each robot is an obstacle for the other.

The controller is yours once it is implemented (notebook 03), else the textbook one
(`practica.nav.naive`), which yours should behave like.
"""),
        code(COMMON + r'''
import practica
from practica.msgs import Bool, PoseStamped
from practica.sim.loader import load_world
from practica.viz.mapview import draw_run
from practica.worlds import list_worlds, resolve_world

CONTROLLER = str(STUDENT_FILE) if STUDENT else "practica.nav.naive"
print("controller:", CONTROLLER)
print("bundled worlds:", ", ".join(list_worlds()))


def world_scenario(world: str, goal, timeout: float = 60.0, tolerance: float = 0.4) -> Scenario:
    """A scenario on a bundled world, starting where the world puts its (first) robot."""
    path = Path(resolve_world(world))
    start = load_world(path).vehicles[0].init_pose
    return Scenario(name=f"{world} -> {goal}", world=path, start=(start.x, start.y, start.yaw), goal=tuple(goal),
                    timeout=timeout, tolerance=tolerance)
'''),
        md(r"""
## 1 · The lab's world and the SLAM tutorial map

Worlds with an **occupancy grid** instead of a few walls: the laser sees every cell's edge, so
"an obstacle" is whatever run of adjacent beams the clustering groups. Three runs:

- `demo_1robot`: down the lab's corridor, 20 m;
- `mvsim_slam`: towards the curved wall at the bottom left;
- `mvsim_slam`: into the bay between two bends at the bottom, a goal surrounded on three sides.
"""),
        code(r'''
runs = {
    "demo_1robot: corridor": world_scenario("demo_1robot", (20.0, 0.0)),
    "mvsim_slam: curved wall": world_scenario("mvsim_slam", (14.0, 13.0)),
    "mvsim_slam: the bay": world_scenario("mvsim_slam", (30.0, 12.0)),
}
results = {}
t0 = time.perf_counter()
for label, sc in runs.items():
    results[label] = r = run_scenario(CONTROLLER, sc)
    print(f"{label:26s} {r.outcome:9s} t = {r.time:5.1f} s  final distance {r.final_distance:5.2f} m  "
          f"omega sign changes {r.omega_sign_changes:3d}  ({r.wall_time:.1f} s wall)")
print(f"{time.perf_counter() - t0:.1f} s")
'''),
        code(r'''
fig, axs = plt.subplots(1, 3, figsize=(17, 5))
views = [(-12, 24, -8, 8), (8, 34, 6, 28), (8, 38, 4, 28)]
for ax, (label, r), view in zip(axs, results.items(), views):
    sc = runs[label]
    draw_world(ax, scenario_world(sc), vehicles=False)
    ax.plot(r.trajectory[:, 1], r.trajectory[:, 2], lw=2, color="tab:blue")
    ax.plot(*sc.start[:2], "o", color="tab:green", ms=8)
    ax.plot(*sc.goal, "*", color="gold", ms=16, mec="k")
    ax.set_xlim(view[:2]); ax.set_ylim(view[2:])
    ax.set_title(f"{label}: {r.outcome}")
plt.tight_layout()
assert results["demo_1robot: corridor"].outcome == "success"
'''),
        md(r"""
The bay is the U-trap again, drawn by a real map: the goal sits between two bends of the wall,
within the influence distance of both, and the textbook field weaves in front of it until the
timeout. `practica.nav.improved` (notebook 04) gets in; it is slower to *compute* in grid worlds
(it bridges gaps between many small clusters), so it is not run here. Try it:
`run_scenario("practica.nav.improved", runs["mvsim_slam: the bay"])`.

## 2 · Two robots at once (`demo_2robots`)

In a multi-robot world MVSim puts each vehicle's topics under its name: `/r1/laser1`,
`/r1/base_pose_ground_truth`, `/r1/cmd_vel`, and the same for `r2`. The controller does not change:
it takes its topic names as arguments (they are *relative* names, exactly as in ROS, where you
would start the node in namespace `r1` instead: `ros2 run reactive_nav potential_fields_nav
--ros-args -r __ns:=/r1`). One node per robot, one context, one simulator:
"""),
        code(r'''
def two_robots(goals: dict, controller: str = CONTROLLER, timeout: float = 60.0):
    """Run one controller node per robot of demo_2robots; trails, reached, collided, time."""
    module = load_controller(controller)
    ctx = practica.connect("sim", world="demo_2robots", seed=0)
    sim = ctx.sim
    monitor = ctx.create_node("monitor")
    ctrls, trails, hits = {}, {name: [] for name in goals}, dict.fromkeys(goals, False)
    for name, goal in goals.items():
        def topic(base, n=name):
            return sim.topic(n, base).lstrip("/")      # "r1/laser1": relative, like a ROS namespace
        node = ctx.create_node(f"nav_{name}")
        ctrls[name] = module.create_controller(node, laser_topic=topic("laser1"),
                                               pose_topic=topic("base_pose_ground_truth"),
                                               goal_topic=topic("goal_pose"), cmd_topic=topic("cmd_vel"))
        monitor.create_subscription(Bool, topic("collision"),
                                    lambda m, n=name: hits.__setitem__(n, hits[n] or m.data), 10)
        goal_msg = PoseStamped()
        goal_msg.header.frame_id = "map"
        goal_msg.pose.position.x, goal_msg.pose.position.y = goal
        monitor.create_publisher(PoseStamped, topic("goal_pose"), 1).publish(goal_msg)

    def sample():
        for n in goals:
            p = sim.vehicle(n).pose
            trails[n].append((p.x, p.y))

    monitor.create_timer(0.1, sample)
    print("topics:", ", ".join(t for t in sorted(ctx.graph().topics) if t.endswith(("laser1", "cmd_vel"))))
    ctx.spin_until(lambda: all(c.reached for c in ctrls.values()), timeout)
    out = {"trails": {n: np.array(t) for n, t in trails.items()}, "reached": {n: c.reached for n, c in ctrls.items()},
           "collided": hits, "time": ctx.now()}
    ctx.shutdown()
    return out


def plot_two(result, goals, title):
    world = load_world(resolve_world("demo_2robots"))
    fig, ax = plt.subplots(figsize=(10, 3.5))
    draw_run(ax, world, result["trails"])
    for name, g in goals.items():
        ax.plot(*g, "*", ms=14, mec="k")
        ax.annotate(name, g, textcoords="offset points", xytext=(6, 6))
    ax.set_xlim(-13, 20); ax.set_ylim(-4, 7)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(f"{title}: reached {result['reached']}, touched {result['collided']}, t = {result['time']:.1f} s")


crossing = {"r1": (5.0, -2.0), "r2": (10.0, 2.0)}
t0 = time.perf_counter()
res_cross = two_robots(crossing)
print(f"{time.perf_counter() - t0:.1f} s wall")
plot_two(res_cross, crossing, "paths that cross")
'''),
        md(r"""
Now a **head-on swap**: each robot's goal is just past the other's start, on the same line.
"""),
        code(r'''
swap = {"r1": (0.0, 0.0), "r2": (12.0, 0.0)}
t0 = time.perf_counter()
res_swap = two_robots(swap)
print(f"{time.perf_counter() - t0:.1f} s wall")
plot_two(res_swap, swap, "head-on swap")
'''),
        md(r"""
## 3 · Discussion

- **Namespaces are what make multi-robot work cheap.** Nothing in the controller names a
  robot; it only uses relative topic names. In ROS 2 the same node is started twice in two
  namespaces (`-r __ns:=/r1`, or a launch file with `PushRosNamespace`), and `/tf` frames get a
  prefix (`r1/base_link`) the same way. Hard-coding `/cmd_vel` with a leading slash is the bug
  that breaks this: both nodes would drive the same robot.
- **The other robot is an obstacle the field does not understand.** Potential fields assume
  static obstacles: each robot sees the other as a wall and is pushed away *now*, not where the
  other will be. On crossing paths that is enough. Head-on, both are pushed symmetrically: they
  slow down face to face and each swerves by the same rule; the plot's "touched" says whether
  they made contact on the way (with the textbook field they usually do, or deadlock). Breaking the symmetry needs a convention (both keep right, a priority by name),
  or a method that uses the others' velocities: velocity obstacles / ORCA (van den Berg et al.
  2011), or DWA with predicted motion.
- **A real map is harder than the suite.** The grid worlds have bays and bends that act as
  U-traps and funnels (section 1): the same failures as notebook 04, without anyone designing
  them. That is why the grader runs hidden scenarios too: a controller tuned to the suite is not
  yet a controller.
- **Questions.** What is the smallest change to the controller that makes the head-on swap
  succeed (hint: a bias in the turn direction when an obstacle is dead ahead)? Would it still
  pass `door_centred`? How would the head-on swap change if one robot had a 2x higher `v_max`?
"""),
    ]
    return _notebook(cells)


def _notebook(cells) -> nbformat.NotebookNode:
    nb = new_notebook(cells=cells)
    nb.metadata["kernelspec"] = KERNEL
    nb.metadata["language_info"] = {"name": "python"}
    return nb


def main() -> None:
    for name, build in (("04_improving_potential_fields.ipynb", nb04), ("05_other_worlds.ipynb", nb05)):
        nb = build()
        nbformat.validate(nb)
        (HERE / name).write_text(nbformat.writes(nb) + "\n", encoding="utf-8")
        print(f"wrote {HERE / name}")


if __name__ == "__main__":
    main()
