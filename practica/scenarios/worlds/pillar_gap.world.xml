<?xml version="1.0"?>
<!-- Two pillars (r = 0.4 m) with a 1.4 m gap: the 1.0 m wide robot fits, its 0.67 m safety circle barely does. -->
<mvsim_world version="1.0">
	<simul_timestep>0</simul_timestep>
	<include file="pillars.xml" />
	<walls>
		<wallThickness>0.1</wallThickness>
		<shape>
		<pt>-4 -7</pt> <pt>16 -7</pt>
		<pt>16 -7</pt> <pt>16 7</pt>
		<pt>16 7</pt> <pt>-4 7</pt>
		<pt>-4 7</pt> <pt>-4 -7</pt>
		</shape>
	</walls>
	<block class="pillar_r04"><init_pose>5 1.1 0</init_pose></block>
	<block class="pillar_r04"><init_pose>5 -1.1 0</init_pose></block>
	<include file="lab_robot.xml" />
</mvsim_world>
