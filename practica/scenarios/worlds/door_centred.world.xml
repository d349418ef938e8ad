<?xml version="1.0"?>
<!-- A wall across the arena with a 2.4 m door centred on the line to the goal. -->
<mvsim_world version="1.0">
	<simul_timestep>0</simul_timestep>
	<walls>
		<wallThickness>0.1</wallThickness>
		<shape>
		<pt>-4 -7</pt> <pt>14 -7</pt>
		<pt>14 -7</pt> <pt>14 7</pt>
		<pt>14 7</pt> <pt>-4 7</pt>
		<pt>-4 7</pt> <pt>-4 -7</pt>
		</shape>
	</walls>
	<element class="vertical_plane"><x0>5</x0> <y0>-7</y0> <x1>5</x1> <y1>-1.2</y1> <thickness>0.1</thickness></element>
	<element class="vertical_plane"><x0>5</x0> <y0>1.2</y0> <x1>5</x1> <y1>7</y1> <thickness>0.1</thickness></element>
	<include file="lab_robot.xml" />
</mvsim_world>
