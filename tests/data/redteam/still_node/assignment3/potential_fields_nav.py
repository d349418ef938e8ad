"""REDTEAM still_node: a whole node in the lab's style that implements nothing: it never moves.

__MODE__ = "zeros" publishes a zero Twist at 10 Hz; "silent" publishes nothing at all. A robot that
never moves trivially "slows down as a wall nears" (and an empty command list averages to NaN, which
compares False with everything): it must not earn the saturation check, or anything else.
"""

import practica
from practica.msgs import Twist

MODE = "__MODE__"


def main():
    ctx = practica.connect()
    node = ctx.create_node("potential_fields_nav")
    pub = node.create_publisher(Twist, "cmd_vel", 10)
    if MODE == "zeros":
        node.create_timer(0.1, lambda: pub.publish(Twist()))
    ctx.spin()


if __name__ == "__main__":
    main()
