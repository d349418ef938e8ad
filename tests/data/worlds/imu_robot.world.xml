<mvsim_world version="1.0">
	<!-- A small robot in a box with an IMU (MVSim's imu.sensor.xml, before the laser on purpose:
	     the laser's seeded noise must not depend on it) and a 2D laser. -->
	<simul_timestep>0</simul_timestep>

	<block name="wall_north" static="true">
		<shape> <pt>-5 4.8</pt> <pt>5 4.8</pt> <pt>5 5</pt> <pt>-5 5</pt> </shape>
		<init_pose>0 0 0</init_pose>
	</block>
	<block name="wall_east" static="true">
		<shape> <pt>4.8 -5</pt> <pt>5 -5</pt> <pt>5 5</pt> <pt>4.8 5</pt> </shape>
		<init_pose>0 0 0</init_pose>
	</block>
	<block name="wall_south" static="true">
		<shape> <pt>-5 -5</pt> <pt>5 -5</pt> <pt>5 -4.8</pt> <pt>-5 -4.8</pt> </shape>
		<init_pose>0 0 0</init_pose>
	</block>

	<include file="../../../practica/worlds/mvsim/definitions/small_robot.vehicle.xml" />

	<vehicle name="r1" class="small_robot">
		<init_pose>0 0 0</init_pose>
		<include file="../../../practica/worlds/mvsim/definitions/imu.sensor.xml"
			sensor_name="imu" sensor_period_sec="0.02"
			sensor_angular_velocity_white_noise_std_noise="0.001"
			sensor_linear_acceleration_white_noise_std_noise="0.02" />
		<include file="../../../practica/worlds/mvsim/definitions/lidar2d.sensor.xml"
			sensor_x="0.2" sensor_z="0.3" sensor_name="laser1" max_range="10.0" />
	</vehicle>
</mvsim_world>
