<?xml version="1.0"?>
<!-- tf2_msgs' message half (TFMessage only; its services and actions are not built), for a
     ROS 2 install made of PyPI wheels, where tf2_msgs has no wheel. `practica setup ros2`
     builds it with the PyPI rosidl toolchain. -->
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>tf2_msgs/msg/TFMessage for /tf and /tf_static (built by practica setup ros2)</description>
  <maintainer email="practica@example.invalid">practica developers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
