<!--
  The lab's robot (MVSim's small_robot: differential drive, 1.0 m x 1.0 m, twist_pid) with its
  2D lidar 0.5 m ahead of base_link, exactly as in mvsim_slam.world.xml. The scenario's `start`
  replaces this init_pose.
-->
<include file="../../worlds/mvsim/definitions/small_robot.vehicle.xml" />
<vehicle name="r1" class="small_robot">
	<init_pose>0 0 0</init_pose>
	<include file="../../worlds/mvsim/definitions/lidar2d.sensor.xml"
	  sensor_x="0.5" sensor_y="0" sensor_z="0.61" sensor_yaw="0"
	  sensor_name="laser1" raytrace_3d="false" />
</vehicle>
