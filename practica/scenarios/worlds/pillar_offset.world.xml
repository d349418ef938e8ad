<?xml version="1.0"?>
<!-- One pillar (r = 0.4 m) 0.8 m off the straight line from start to goal. -->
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
	<block class="pillar_r04"><init_pose>5 0.8 0</init_pose></block>
	<include file="lab_robot.xml" />
</mvsim_world>
