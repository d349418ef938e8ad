<?xml version="1.0"?>
<!-- Open field: an empty 20 m x 14 m arena. -->
<mvsim_world version="1.0">
	<simul_timestep>0</simul_timestep>
	<walls>
		<wallThickness>0.1</wallThickness>
		<shape>
		<pt>-4 -7</pt> <pt>16 -7</pt>
		<pt>16 -7</pt> <pt>16 7</pt>
		<pt>16 7</pt> <pt>-4 7</pt>
		<pt>-4 7</pt> <pt>-4 -7</pt>
		</shape>
	</walls>
	<include file="lab_robot.xml" />
</mvsim_world>
