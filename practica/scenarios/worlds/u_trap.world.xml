<?xml version="1.0"?>
<!-- A U-shaped trap (3 m deep, 4 m wide, open towards the robot) between the start and the goal. -->
<mvsim_world version="1.0">
	<simul_timestep>0</simul_timestep>
	<walls>
		<wallThickness>0.1</wallThickness>
		<shape>
		<pt>-4 -8</pt> <pt>16 -8</pt>
		<pt>16 -8</pt> <pt>16 8</pt>
		<pt>16 8</pt> <pt>-4 8</pt>
		<pt>-4 8</pt> <pt>-4 -8</pt>
		</shape>
	</walls>
	<element class="vertical_plane"><x0>3</x0> <y0>2</y0> <x1>6</x1> <y1>2</y1> <thickness>0.1</thickness></element>
	<element class="vertical_plane"><x0>6</x0> <y0>2</y0> <x1>6</x1> <y1>-2</y1> <thickness>0.1</thickness></element>
	<element class="vertical_plane"><x0>6</x0> <y0>-2</y0> <x1>3</x1> <y1>-2</y1> <thickness>0.1</thickness></element>
	<include file="lab_robot.xml" />
</mvsim_world>
