<?xml version="1.0"?>
<!-- A funnel narrowing from 6 m to a 2 m wide, 6 m long corridor (0.45 m free each side of the 1.0 m wide robot). -->
<mvsim_world version="1.0">
	<simul_timestep>0</simul_timestep>
	<walls>
		<wallThickness>0.1</wallThickness>
		<shape>
		<pt>-4 -7</pt> <pt>18 -7</pt>
		<pt>18 -7</pt> <pt>18 7</pt>
		<pt>18 7</pt> <pt>-4 7</pt>
		<pt>-4 7</pt> <pt>-4 -7</pt>
		</shape>
	</walls>
	<element class="vertical_plane"><x0>3</x0> <y0>3.5</y0> <x1>6</x1> <y1>1</y1> <thickness>0.1</thickness></element>
	<element class="vertical_plane"><x0>3</x0> <y0>-3.5</y0> <x1>6</x1> <y1>-1</y1> <thickness>0.1</thickness></element>
	<element class="vertical_plane"><x0>6</x0> <y0>1</y0> <x1>12</x1> <y1>1</y1> <thickness>0.1</thickness></element>
	<element class="vertical_plane"><x0>6</x0> <y0>-1</y0> <x1>12</x1> <y1>-1</y1> <thickness>0.1</thickness></element>
	<include file="lab_robot.xml" />
</mvsim_world>
