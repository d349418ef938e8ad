"""Generate notebooks 00, 01 and 02 (outputs stripped) from the cell text below.

    python notebooks/_build.py          # rewrite the .ipynb files next to this script

The notebooks are written from here so their source is reviewable as plain Python and every
notebook has the same set-up cell. Notebook 03 has its own generator (``_build_03.py``).
Edit the cells here, not in JupyterLab, then regenerate.

Testing: ``python -m pytest --nbval-lax notebooks/00_getting_started.ipynb ...``. Outputs are
not compared (nbval-lax); every check is an ``assert`` inside a cell, so a failing check fails
the run. Cells are deterministic on the ``sim`` backend (seeded world, simulated clock).
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

KERNEL = {"name": "python3", "display_name": "Python 3 (ipykernel)", "language": "python"}


def md(text: str):
    return new_markdown_cell(text.strip("\n"))


def code(text: str, *, tags: list[str] | None = None):
    cell = new_code_cell(text.strip("\n"))
    if tags:
        cell.metadata["tags"] = tags
    return cell


SETUP = '''
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import practica
from practica import tools

# Where the messages go: "sim" (built-in simulator, no ROS needed), "ros2" or "ros1".
# Leave it alone to use the PRACTICA_BACKEND environment variable (default "sim").
BACKEND = os.environ.get("PRACTICA_BACKEND", "sim")
SIM = BACKEND == "sim"

ROOT = next(p for p in [Path.cwd(), *Path.cwd().parents] if (p / "assignments").is_dir())
OUTPUTS = ROOT / "outputs"          # screenshots and plots for your report (not versioned)
OUTPUTS.mkdir(exist_ok=True)
%matplotlib inline
print(f"backend: {BACKEND}   project: {ROOT}")
'''


def connect_cell(world: str) -> str:
    return f'''
if SIM:
    ctx = practica.connect("sim", world="{world}", seed=0)   # the built-in simulator runs the world
else:
    # Real ROS: start MVSim first, in a terminal:  ros2 launch mvsim {world}.launch.py
    ctx = practica.connect(BACKEND)
    ctx.start()                      # spin in the background so discovery and messages flow
    ctx.spin_for(2.0)                # give discovery a moment
ctx
'''


# --------------------------------------------------------------------------------------------
# 00: getting started
# --------------------------------------------------------------------------------------------
def nb00():
    cells = [
        md('''
# 00 · Getting started: nodes, topics, messages and the simulator

This course follows the lab *Experiencing ROS 2*: you run **MVSim** (a light multi-vehicle
simulator) and talk to it the way every ROS program does, through **topics**. These notebooks
run the same lab anywhere:

* on the **built-in simulator** (`BACKEND = "sim"`, the default): it loads MVSim's own world
  files and publishes what `mvsim_node` publishes, with no ROS install;
* on **live ROS 2 or ROS 1** (`BACKEND = "ros2"` / `"ros1"`): the same code talks to a real
  MVSim (or a real robot).

In this notebook: what nodes, topics and messages are; how the backend is chosen; the lab's worlds
(`demo_1robot` on the UMA campus map, and a small indoor world); and the robot's laser.
'''),
        code(SETUP),
        md('''
## ROS in one picture

A ROS system is a set of **nodes** (programs) that exchange **messages** over named **topics**.
A node *publishes* on a topic without knowing who listens; any node can *subscribe*. The
simulator is one node (`/mvsim`); it publishes the laser scans on `/laser1` and listens on
`/cmd_vel` for velocity commands. A controller you write is another node that does the opposite:

* nodes: ellipses; topics: boxes; an arrow goes from a publisher to a topic and from a topic to a
  subscriber (this is what `rqt_graph` draws; in notebook 01 you draw the real one).
'''),
        code('''
from practica.node.graph import GraphSnapshot, NodeInfo, TopicInfo
from practica.viz.graph import plot_graph

sketch = GraphSnapshot(
    nodes={"/mvsim": NodeInfo("/mvsim", publishers={"/laser1": ["sensor_msgs/msg/LaserScan"]},
                              subscribers={"/cmd_vel": ["geometry_msgs/msg/Twist"]}),
           "/my_controller": NodeInfo("/my_controller", publishers={"/cmd_vel": ["geometry_msgs/msg/Twist"]},
                                      subscribers={"/laser1": ["sensor_msgs/msg/LaserScan"]})},
    topics={"/laser1": TopicInfo("/laser1", ["sensor_msgs/msg/LaserScan"], ["/mvsim"], ["/my_controller"]),
            "/cmd_vel": TopicInfo("/cmd_vel", ["geometry_msgs/msg/Twist"], ["/my_controller"], ["/mvsim"])},
)
fig = plot_graph(sketch, title="a simulator and a controller (red: the loop closing back)")
plt.show()
'''),
        md('''
## Messages

Every topic carries one message **type**. `geometry_msgs/msg/Twist` is a velocity: `linear`
(m/s) and `angular` (rad/s) vectors; a ground robot uses `linear.x` (forwards) and `angular.z`
(turning left). practica's messages have exactly the ROS field names, so code written here reads
like rclpy code:
'''),
        code('''
from practica.msgs import LaserScan, Twist

cmd = Twist()
cmd.linear.x = 0.5      # m/s forwards
cmd.angular.z = 0.2     # rad/s, counter-clockwise (left)
print(Twist.ros2_type())
print(tools.format_message(cmd))
assert cmd.linear.x == 0.5 and Twist.ros2_type() == "geometry_msgs/msg/Twist"
'''),
        md('''
## Choosing the backend

`practica.connect(BACKEND, ...)` opens a connection to a graph. On `sim`, `world=` names the
MVSim world file to simulate (a bundled one, or a path to any `.world.xml`); on ROS, you start
MVSim yourself (`ros2 launch mvsim demo_1robot.launch.py`) and connect without a world. The set-up
cell above reads `PRACTICA_BACKEND`; change `BACKEND` there to switch.

| backend | what carries the messages | simulated time |
|---|---|---|
| `sim` | in-process, the simulator runs inside this kernel | as fast as the CPU allows, or paced to the wall clock |
| `ros2` | rclpy (DDS) | wall clock |
| `ros1` | rospy + `roscore` | wall clock |
'''),
        code(connect_cell("demo_1robot")),
        md('''
## The lab's world: `demo_1robot`

The lab's first world is an Ackermann car (`car_ackermann`, front-wheel steering like a real
car) on an occupancy grid of the UMA campus. The grid is a picture: white cells are free, black
cells are walls and obstacles, grey cells are unknown (the laser does not see through them, but
nothing collides there). Here is the whole map, then the corridor where the car starts.
'''),
        code('''
from practica.sim.node import load_world_spec
from practica.viz import draw_world, footprint_patch
from practica.worlds import list_worlds

print("bundled worlds:", ", ".join(list_worlds()))
campus = ctx.sim.world if SIM else load_world_spec("demo_1robot")   # the world file, drawn without simulating
car = campus.vehicles[0]
print(f"vehicle {car.name}: {car.dynamics.kind} dynamics, lasers {[l.name for l in car.lasers]}")

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 6))
draw_world(ax1, campus)
ax1.set_title("uma_campus (whole map, 0.08 m cells)")
draw_world(ax2, campus)
ax2.set_xlim(-8, 30); ax2.set_ylim(-8, 14)
ax2.set_title("the corridor where the car starts (blue)")
plt.show()
assert campus.grids and campus.vehicles[0].dynamics.kind == "ackermann"
'''),
        md('''
A small indoor world, `mvsim_slam`, with a differential-drive robot (two wheels, turns on the
spot), is handy for quick experiments:
'''),
        code('''
slam = load_world_spec("mvsim_slam")
fig, ax = plt.subplots(figsize=(7, 4.5))
draw_world(ax, slam)
ax.set_title(f"mvsim_slam: robot '{slam.vehicles[0].name}' ({slam.vehicles[0].dynamics.kind})")
plt.show()
'''),
        md('''
## The robot's sensors: a laser scan

`/laser1` carries `sensor_msgs/msg/LaserScan`: `ranges[i]` is the distance (m) measured along
the beam at angle `angle_min + i * angle_increment` in the **sensor's** frame (x forwards, y to
the left). A beam with no return reads `range_max`. `tools.topic_echo` is `ros2 topic echo
--once`: it waits (bounded) for the next message.
'''),
        code('''
scan = tools.topic_echo(ctx, "/laser1", timeout=5.0)[0]
n = len(scan.ranges)
print(f"{n} beams from {np.degrees(scan.angle_min):.0f} to {np.degrees(scan.angle_max):.0f} deg, "
      f"max range {scan.range_max} m, frame '{scan.header.frame_id}'")
print(tools.format_message(scan, max_items=5))
assert n >= 2 and abs(scan.angle_min + (n - 1) * scan.angle_increment - scan.angle_max) < 1e-6
'''),
        md('''
Plotted in the sensor frame (left), then placed on the map with the robot's pose and the
sensor's mounting position on the car (right): the dots outline the corridor walls and pillars.
'''),
        code('''
from practica.msgs import scan_to_points, yaw_from_quaternion

gt = tools.topic_echo(ctx, "/base_pose_ground_truth")[0]          # where the robot really is
p = gt.pose.pose
robot = (p.position.x, p.position.y, yaw_from_quaternion(p.orientation))
mount = next(l.pose for l in car.lasers if l.name == "laser1")       # laser1 sits 1.7 m ahead of base_link
c, s = np.cos(robot[2]), np.sin(robot[2])
sensor = (robot[0] + c * mount.x - s * mount.y, robot[1] + s * mount.x + c * mount.y, robot[2] + mount.yaw)

local = scan_to_points(scan)                         # sensor frame
world_pts = scan_to_points(scan, sensor_pose=sensor)  # world frame

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5))
ax1.plot(local[:, 0], local[:, 1], ".", ms=3, color="tab:red")
ax1.plot(0, 0, "^", ms=12, color="tab:blue")
ax1.set_aspect("equal"); ax1.grid(alpha=0.3)
ax1.set_title("laser1 in its own frame (x forwards)"); ax1.set_xlabel("x [m]"); ax1.set_ylabel("y [m]")
draw_world(ax2, campus, vehicles=False)
ax2.add_patch(footprint_patch(car.dynamics.chassis.footprint, practica.sim.spec.Pose2D(*robot)))
ax2.plot(world_pts[:, 0], world_pts[:, 1], ".", ms=3, color="tab:red")
ax2.set_xlim(robot[0] - 10, robot[0] + 40); ax2.set_ylim(robot[1] - 12, robot[1] + 14)
ax2.set_title("the same scan on the map")
plt.show()
assert len(local) > 10, "the laser should see the corridor walls"
'''),
        md('''
## What next

* **01_topics**: Assignment 1, every topic of `demo_1robot`, who publishes and who subscribes,
  the graph, `echo` and `hz`, and your answer table with a checker.
* **02_manual_control**: Assignment 2, drive the car by publishing `Twist` on `/cmd_vel`, by
  code and with a teleop panel, and crash it (on purpose).
'''),
        code('''
ctx.shutdown()
'''),
    ]
    return cells


# --------------------------------------------------------------------------------------------
# 01: topics (Assignment 1)
# --------------------------------------------------------------------------------------------
def nb01():
    cells = [
        md('''
# 01 · Assignment 1: analysing topics

> *Run the demo world with a robot with `ros2 launch mvsim demo_1robot.launch.py`. Check the
> available topics and include them in a list below, also stating which nodes publish/subscribe
> to them (`rqt_graph` can help here).*

Each command-line tool of the lab has a Python twin in `practica.tools` that works on every
backend:

| lab (terminal) | here |
|---|---|
| `ros2 launch mvsim demo_1robot.launch.py` | `practica.connect("sim", world="demo_1robot")` |
| `ros2 topic list -t` | `tools.topic_list(ctx)` |
| `ros2 node list` / `ros2 node info /mvsim` | `tools.node_list(ctx)` / `tools.node_info(ctx, "/mvsim")` |
| `rqt_graph` | `plot_graph(ctx.graph())` |
| `ros2 topic echo /odom --once` | `tools.topic_echo(ctx, "/odom")` |
| `ros2 topic hz /laser1` | `tools.topic_hz(ctx, "/laser1")` |

Your answer goes in `assignments/assignment1/answers.yaml` (the end of this notebook checks it).
'''),
        code(SETUP),
        code(connect_cell("demo_1robot")),
        md('''
## Which topics exist?

`ros2 topic list -t`: every topic with its message type. (ROS 2 also shows `/parameter_events`
and `/rosout`, which every node creates; they are left out here.)
'''),
        code('''
topics = tools.topic_list(ctx)
print(topics)
if SIM:
    assert {"/cmd_vel", "/odom", "/laser1", "/base_pose_ground_truth", "/collision", "/tf"} <= set(topics.names())
    assert topics.types()["/laser1"] == ["sensor_msgs/msg/LaserScan"]
'''),
        md('''
## Who publishes, who subscribes?

`ros2 node list` and then `ros2 node info /mvsim`, the listing the lab shows: the simulator
**subscribes** to one topic, the velocity command, and **publishes** everything else: odometry,
the true pose, the lasers, the map, the car's shape, the transforms and the collision flag.
'''),
        code('''
print("nodes:", tools.node_list(ctx))
info = tools.node_info(ctx, "/mvsim")
print(info.describe())
if SIM:
    assert list(info.subscribers) == ["/cmd_vel"]
    assert "/odom" in info.publishers and "/laser1" in info.publishers
'''),
        md('''
`ros2 topic info -v` looks at one topic from the other side:
'''),
        code('''
print(tools.topic_info(ctx, "/cmd_vel").describe())
'''),
        md('''
## The graph (`rqt_graph`)

Nodes are ellipses, topics are boxes. Alone, the simulator is a star: everything it publishes
goes nowhere yet. Add two nodes of our own, a listener of the laser and odometry (as RViz is in
the lab's picture) and a commander of `/cmd_vel` (as a teleop is), and the arrows connect.
'''),
        code('''
from practica.msgs import LaserScan, Odometry, Twist
from practica.viz.graph import plot_graph

fig = plot_graph(ctx.graph(), title="demo_1robot: the simulator alone")
plt.show()

listener = ctx.create_node("my_listener")
listener.create_subscription(LaserScan, "/laser1", lambda msg: None, 10)
listener.create_subscription(Odometry, "/odom", lambda msg: None, 10)
commander = ctx.create_node("my_commander")
commander_pub = commander.create_publisher(Twist, "/cmd_vel", 10)

graph = ctx.graph()
fig = plot_graph(graph, title="with a listener and a commander (red: the loop back into /mvsim)")
fig.savefig(OUTPUTS / "01_graph.png", bbox_inches="tight")
plt.show()
assert "/my_listener" in graph.topic("/laser1").subscribers
assert graph.topic("/cmd_vel").publishers == ["/my_commander"]
'''),
        md('''
## Looking inside a message (`ros2 topic echo`)

One odometry message: a header (time stamp and frame), the pose of `base_link` in the `odom`
frame (position and orientation as a quaternion) and a twist. Long arrays are shortened.
'''),
        code('''
odom = tools.topic_echo(ctx, "/odom", timeout=5.0)[0]
print(tools.format_message(odom, max_items=4))
assert odom.header.frame_id == "odom" and odom.child_frame_id == "base_link"
'''),
        md('''
## How often? (`ros2 topic hz`)

MVSim publishes odometry, the true pose, TF and the collision flag every 20 ms (50 Hz); each
laser at its own `sensor_period` (the world's `lidar2d.sensor.xml` says 0.05 s: 20 Hz). On the
simulator the rate is measured in *simulated* seconds, so this takes a fraction of a second.
'''),
        code('''
rates = {}
for topic in ("/laser1", "/odom"):
    hz = tools.topic_hz(ctx, topic, duration=2.0)
    rates[topic] = hz.rate
    print(hz)
if SIM:
    assert abs(rates["/laser1"] - 20.0) < 1.0, rates
    assert abs(rates["/odom"] - 50.0) < 1.0, rates
'''),
        md('''
## Your answer

Fill `assignments/assignment1/answers.yaml`: one entry per topic with its **type**, its
**publishers** and its **subscribers** (node names, e.g. `/mvsim`). Leave out `my_listener` and
`my_commander`: they are this notebook's helpers, not part of the lab's system. Open the file in
JupyterLab's editor, or edit the table in the next cell and save it from there.
'''),
        code('''
from practica.checks import assignment1 as a1

ANSWERS = ROOT / "assignments" / "assignment1" / "answers.yaml"
answers = a1.load_answers(ANSWERS)
print(f"{ANSWERS.relative_to(ROOT)}: {len(answers.get('topics') or {})} topic(s) answered so far")

# To edit here instead of in the file, change the table and uncomment the save line, e.g.:
# answers["topics"]["/cmd_vel"] = {"type": "geometry_msgs/msg/Twist", "publishers": [], "subscribers": ["/mvsim"]}
# a1.save_answers(ANSWERS, answers)
'''),
        md('''
### Check it

The checker compares your table with the live graph and lists every difference: missing topics,
wrong types, a publisher or subscriber that is missing or wrong, topics that do not exist.
Type names may be written the ROS 1 way (`geometry_msgs/Twist`) too.
'''),
        code('''
HELPERS = ["/my_listener", "/my_commander"]      # this notebook's own nodes: not part of the answer
report = a1.check_answers(answers, ctx.graph(), ignore_nodes=HELPERS)
print(report)
print(f"score: {report.score:.0%}")
'''),
        md('''
What the feedback looks like for a half-right answer (the checker's own test; it does not reveal
the rest of the table):
'''),
        code('''
example = {"topics": {
    "/cmd_vel": {"type": "geometry_msgs/Twist", "publishers": ["/mvsim"], "subscribers": []},
    "/odom": {"type": "geometry_msgs/msg/Pose", "publishers": ["/mvsim"], "subscribers": []},
    "/scan": {"type": "sensor_msgs/msg/LaserScan", "publishers": ["/mvsim"], "subscribers": []},
}}
demo_report = a1.check_answers(example, ctx.graph(), ignore_nodes=HELPERS)
for p in demo_report.problems:
    if p.topic in ("/cmd_vel", "/odom", "/scan"):
        print("-", p)
kinds = {(p.kind, p.topic) for p in demo_report.problems}
assert ("wrong_publisher", "/cmd_vel") in kinds and ("missing_subscriber", "/cmd_vel") in kinds
assert ("wrong_type", "/odom") in kinds and ("extra_topic", "/scan") in kinds
assert ("missing_topic", "/laser1") in kinds
'''),
        code('''
ctx.shutdown()
'''),
    ]
    return cells


# --------------------------------------------------------------------------------------------
# 02: manual control (Assignment 2)
# --------------------------------------------------------------------------------------------
def nb02():
    cells = [
        md('''
# 02 · Assignment 2: manually controlling the robot

> *One of the topics MVSim is subscribed to is `/cmd_vel`, so we can send motion commands to the
> robot:*
>
> `ros2 topic pub /cmd_vel geometry_msgs/msg/Twist "{linear: {x: 0.5, y: 0.0, z: 0.0}, angular: {x: 0.0, y: 0.0, z: 0.0}}"`
>
> *Send some motion commands, and take some screenshots of them and the robot. You can send a
> motion command full of zeros to stop it! Take care commanding the robot, it can crash otherwise!*

This notebook: publish `Twist` from code; replay the lab's drive (along the corridor, an
imprecise left turn, a pillar, the wall) and detect the crash on `/collision`; then drive by hand
with the teleop panel. Answer the questions in `assignments/assignment2/answers.md`.
'''),
        code(SETUP),
        code(connect_cell("demo_1robot")),
        md('''
## Publishing a Twist from code

`ros2 topic pub` repeats its message at 1 Hz until you press Ctrl-C. The same from Python: a
node, a publisher on `/cmd_vel`, and a timer that publishes every 0.1 s.
'''),
        code('''
from practica.msgs import Bool, Odometry, Twist, yaw_from_quaternion

driver = ctx.create_node("my_driver")
cmd_pub = driver.create_publisher(Twist, "/cmd_vel", 10)

command = Twist()
command.linear.x = 0.5              # {linear: {x: 0.5}}: half a metre per second forwards
timer = driver.create_timer(0.1, lambda: cmd_pub.publish(command))

def where() -> tuple[float, float, float]:
    """The true pose (x, y, yaw) from /base_pose_ground_truth."""
    p = tools.topic_echo(ctx, "/base_pose_ground_truth")[0].pose.pose
    return p.position.x, p.position.y, yaw_from_quaternion(p.orientation)

start = where()
ctx.spin_for(4.0)                   # 4 s pass (simulated seconds on sim; instant here)
after = where()
print(f"after 4 s at 0.5 m/s: moved {after[0] - start[0]:.2f} m along x")
if SIM:
    assert 1.0 < after[0] - start[0] < 2.2
'''),
        md('''
### Stopping, and MVSim's watchdog

A command full of zeros stops the robot. And if commands stop arriving, MVSim zeroes the
velocity after **1 s** by itself (so a crashed controller does not drive on): stop the timer and
watch the car roll to a halt.
'''),
        code('''
timer.cancel()                      # no more commands...
ctx.spin_for(0.5)
moving = where()
ctx.spin_for(3.0)                   # ...the watchdog fires 1 s after the last one
stopped = where()
ctx.spin_for(1.0)
still = where()
print(f"moved {stopped[0] - moving[0]:.2f} m after the last command, then {still[0] - stopped[0]:.3f} m in 1 s")
if SIM:
    assert abs(still[0] - stopped[0]) < 0.02, "the watchdog should have stopped the car"
cmd_pub.publish(Twist())            # the zero command, for good measure
'''),
        md('''
## The lab's drive, scripted: along the corridor, turn left, ... crash

The lab report says: *we start by driving the robot along the corridor. Then it turns left, and
as the turn is not exactly 90 deg, when it goes straight again it hits the wall. On its way it
also meets a pillar that slightly changes its path.*

Here is that drive as a small node: a timer plays a list of `(seconds, v, w)` commands. The turn
is 2.6 s at 0.5 rad/s: 1.3 rad, about 75 deg commanded, *not* 90. The `/collision` topic (`std_msgs/Bool`,
50 Hz, true while the chassis touches something) tells us when and where it hit. The live view
shows the map, the car (red while in contact), its trail and the laser points; it runs at
`SPEED` times real time.
'''),
        code('''
from practica.viz.live import LiveView

SPEED = 4.0                                   # realtime factor of the replay (1.0 = real time)
PLAN = [(7.9, 2.0, 0.0),                      # along the corridor, 2 m/s
        (2.6, 1.5, 0.5),                      # turn left: 1.3 rad, about 75 deg (not 90!)
        (12.0, 2.0, 0.0)]                     # straight on again

ctx = practica.connect(BACKEND, world="demo_1robot", seed=0) if SIM else ctx   # a fresh world

class ScriptedDriver:
    """Publish each (duration, v, w) of a plan on /cmd_vel at 10 Hz, then stop."""

    def __init__(self, node, plan):
        self.node, self.plan = node, plan
        self.pub = node.create_publisher(Twist, "/cmd_vel", 10)
        self.t0 = node.get_clock().now().nanoseconds * 1e-9
        self.ends = np.cumsum([d for d, _, _ in plan]) + self.t0
        self.done = False
        node.create_timer(0.1, self.tick)

    def tick(self):
        now = self.node.get_clock().now().nanoseconds * 1e-9
        i = int(np.searchsorted(self.ends, now, side="right"))
        msg = Twist()
        if i < len(self.plan):
            msg.linear.x, msg.angular.z = self.plan[i][1], self.plan[i][2]
        else:
            self.done = True                  # plan over: publish zeros (stop)
        self.pub.publish(msg)

history = []                                  # (t, x, y, yaw) from /base_pose_ground_truth, 50 Hz
contacts = []                                 # (t, x, y) of every /collision == true

def on_pose(msg):
    p = msg.pose.pose
    history.append((ctx.now(), p.position.x, p.position.y, yaw_from_quaternion(p.orientation)))

def on_collision(msg):
    if msg.data and history:
        contacts.append(history[-1][:3])

watcher = ctx.create_node("crash_watcher")
watcher.create_subscription(Odometry, "/base_pose_ground_truth", on_pose, 10)
watcher.create_subscription(Bool, "/collision", on_collision, 10)

view = LiveView(ctx, view_size=34.0, title="demo_1robot: the lab's drive")
view.show()
ctx.start(realtime_factor=SPEED)              # simulate in the background, paced, while the view updates
bot = ScriptedDriver(ctx.create_node("lab_driver"), PLAN)
finished = ctx.spin_until(lambda: bot.done, timeout_sec=sum(d for d, _, _ in PLAN) + 2.0)
ctx.stop()
print(f"plan finished: {finished}; simulated {ctx.now():.1f} s; {len(contacts)} collision messages")
'''),
        md('''
### What happened

Contacts are grouped into episodes (consecutive `true` messages). The last one lasts until the
end: the car is stuck against the wall, its wheels still commanded at 2 m/s.
'''),
        code('''
episodes = []
for t, x, y in contacts:
    if episodes and t - episodes[-1]["end"] <= 0.1:
        episodes[-1].update(end=t, x=x, y=y)
    else:
        episodes.append({"start": t, "end": t, "x": x, "y": y, "x0": x, "y0": y})
for e in episodes:
    print(f"contact from t = {e['start']:.2f} s to {e['end']:.2f} s, first at ({e['x0']:.1f}, {e['y0']:.1f}), "
          f"last at ({e['x']:.1f}, {e['y']:.1f})")
track = np.array(history)
turn_end = PLAN[0][0] + PLAN[1][0] + 0.5
yaw_after_turn = np.degrees(track[track[:, 0] >= turn_end][0, 3])
final = dict(zip(("t", "x", "y", "yaw"), track[-1]))
print(f"heading after the turn: {yaw_after_turn:.1f} deg (90 would follow the side corridor)")
print(f"final pose: x = {final['x']:.2f} m, y = {final['y']:.2f} m, yaw = {np.degrees(final['yaw']):.1f} deg")
if episodes:
    first = episodes[0]
    scraped = np.hypot(first["x"] - first["x0"], first["y"] - first["y0"])
    print(f"the car travelled {scraped:.1f} m while touching something, and its heading changed by "
          f"{np.degrees(final['yaw']) - yaw_after_turn:+.1f} deg after the turn")

shot = view.save(OUTPUTS / "02_crash.png")               # screenshot of the live view
view.stop()
from practica.viz.live import plot_trajectory
fig, ax = plt.subplots(figsize=(7, 7))
plot_trajectory(ax, view.tracker, world=ctx.sim.world if SIM else None,
                title="the lab's drive: corridor, imprecise left turn, pillar, wall")
fig.savefig(OUTPUTS / "02_trajectory.png", bbox_inches="tight")
plt.show()
print("saved", shot.relative_to(ROOT), "and", (OUTPUTS / "02_trajectory.png").relative_to(ROOT))

if SIM:
    assert episodes, "the car should have crashed"
    assert abs(yaw_after_turn - 90.0) > 5.0, "the turn should be imprecise (not 90 deg)"
    last = episodes[-1]
    assert last["end"] >= ctx.now() - 0.5, "the car should still be pressed against the wall at the end"
    assert np.hypot(*(track[-1, 1:3] - track[track[:, 0] >= ctx.now() - 2.0][0, 1:3])) < 0.2, "...and not moving"
    assert final["y"] > 8.0, "the crash happens after the left turn, in the side corridor"
'''),
        md('''
In this run (the simulator is deterministic: the same every time) the car heads about 77 deg
instead of 90 after the turn. Its right side then scrapes along a pillar at about (22.3, 12.8),
which turns it a little further right, and it ends with its nose in the wall of the side
corridor, wheels still spinning.
Look at `outputs/02_crash.png` and `outputs/02_trajectory.png`, and answer the questions in
`assignments/assignment2/answers.md`:

1. What happened when you drove along the corridor and turned?
2. Why does an imprecise turn end in the wall? (What would the heading have to be? What does
   the car *not* do by itself?)
3. What did the pillar do to the path?

Try it: change the turn's duration in `PLAN` (longer turns more) and run the two cells again:
can you find a turn that does *not* hit the wall? Does the car notice the wall coming?
'''),
        md('''
## Your turn: drive it by hand

The teleop panel publishes on `/cmd_vel` at 10 Hz while a command is active (the watchdog would
stop the car otherwise). Buttons latch: **forward** drives on until **stop**; **left**/**right**
steer (the car only turns while moving). Or click the picture and hold the arrow keys. The
readout under the panel is the true pose. **screenshot** and **trajectory** save PNGs in
`outputs/` for your report.

The simulation runs in the background in real time; a fresh world puts the car back at the
start of the corridor.
'''),
        code('''
from practica.viz.teleop import Teleop

ctx = practica.connect(BACKEND, world="demo_1robot", seed=0) if SIM else ctx
teleop = Teleop(ctx, linear=1.0, angular=0.4, outputs=OUTPUTS)
teleop.show()
'''),
        md('''
A quick check that the panel drives (what the **forward** button does), for unattended runs:
'''),
        code('''
import time

ctx.spin_until(lambda: teleop.tracker.pose is not None, timeout_sec=5.0)
before = teleop.tracker.pose
teleop.press("forward")
ctx.spin_until(lambda: np.hypot(teleop.tracker.pose[0] - before[0], teleop.tracker.pose[1] - before[1]) > 0.3,
               timeout_sec=5.0)
teleop.press("stop")
after = teleop.tracker.pose
print(teleop.pose_text())
assert np.hypot(after[0] - before[0], after[1] - before[1]) > 0.3, "forward should move the car"
teleop.save_screenshot(OUTPUTS / "02_teleop.png")
'''),
    ]
    return cells


NOTEBOOKS = {
    "00_getting_started.ipynb": nb00,
    "01_topics.ipynb": nb01,
    "02_manual_control.ipynb": nb02,
}


def build(names: list[str] | None = None) -> list[Path]:
    written = []
    for name, make in NOTEBOOKS.items():
        if names and name not in names:
            continue
        cells = make()
        for i, cell in enumerate(cells):  # stable ids: regenerating gives byte-identical files
            cell.id = f"{name[:2]}-{i:02d}"
        nb = new_notebook(cells=cells, metadata={
            "kernelspec": KERNEL,
            "language_info": {"name": "python", "pygments_lexer": "ipython3"},
        })
        nbformat.validate(nb)
        path = HERE / name
        nbformat.write(nb, path)
        written.append(path)
    return written


if __name__ == "__main__":
    for p in build(sys.argv[1:] or None):
        print("wrote", p)
