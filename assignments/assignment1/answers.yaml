# Assignment 1: analysing topics -- your answer.
#
# Run the lab's world (notebook 01_topics.ipynb does it for you, or on ROS 2:
# `ros2 launch mvsim demo_1robot.launch.py`) and list EVERY topic it has. For each topic give:
#   type:        its message type, as `ros2 topic list -t` prints it (geometry_msgs/msg/Twist;
#                the ROS 1 spelling geometry_msgs/Twist is accepted too)
#   publishers:  the nodes that publish it, e.g. [/mvsim]   ([] if none)
#   subscribers: the nodes that subscribe to it             ([] if none)
# Node and topic names start with "/". Leave out the notebook's helper nodes (my_listener,
# my_commander) and ROS 2's /parameter_events and /rosout (optional).
#
# The format, for one (made-up) topic:
#
#   topics:
#     /example_topic:
#       type: std_msgs/msg/String
#       publishers: [/talker]
#       subscribers: [/listener]
#
# Check your table from the notebook (last section of 01_topics.ipynb), or in Python:
#   from practica.checks import assignment1
#   print(assignment1.check_file("assignments/assignment1/answers.yaml", ctx.graph()))
topics: {}
