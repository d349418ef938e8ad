# tf2_msgs/msg/TFMessage, as ROS 2 Jazzy's tf2_msgs defines it: what /tf and /tf_static carry.
geometry_msgs/TransformStamped[] transforms
