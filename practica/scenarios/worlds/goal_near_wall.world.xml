<?xml version="1.0"?>
<!-- A wall 0.85 m beyond the goal: at the goal the robot's nose is 0.2 m from its surface. -->
<mvsim_world version="1.0">
	<simul_timestep>0</simul_timestep>
	<walls>
		<wallThickness>0.1</wallThickness>
		<shape>
		<pt>-4 -7</pt> <pt>12 -7</pt>
		<pt>12 -7</pt> <pt>12 7</pt>
		<pt>12 7</pt> <pt>-4 7</pt>
		<pt>-4 7</pt> <pt>-4 -7</pt>
		</shape>
	</walls>
	<element class="vertical_plane"><x0>8.85</x0> <y0>-5</y0> <x1>8.85</x1> <y1>5</y1> <thickness>0.1</thickness></element>
	<include file="lab_robot.xml" />
</mvsim_world>
