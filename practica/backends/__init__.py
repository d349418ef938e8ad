"""Backends under the Node API: ``inprocess`` (simulator bus), ``ros2`` (rclpy), ``ros1`` (rospy)."""
