<?xml version="1.0"?>
<!-- A 4 m wide corridor with a pillar (r = 0.4 m) 0.6 m off its axis: a 2.2 m passage on one side, 1.0 m on the other. -->
<mvsim_world version="1.0">
	<simul_timestep>0</simul_timestep>
	<include file="pillars.xml" />
	<walls>
		<wallThickness>0.1</wallThickness>
		<shape>
		<pt>-3 -2</pt> <pt>15 -2</pt>
		<pt>15 -2</pt> <pt>15 2</pt>
		<pt>15 2</pt> <pt>-3 2</pt>
		<pt>-3 2</pt> <pt>-3 -2</pt>
		</shape>
	</walls>
	<block class="pillar_r04"><init_pose>6 0.6 0</init_pose></block>
	<include file="lab_robot.xml" />
</mvsim_world>
