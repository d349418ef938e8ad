<?xml version="1.0"?>
<!-- A pillar (r = 0.4 m) 1.15 m beyond the goal: at the goal the robot's nose is 0.15 m from it. -->
<mvsim_world version="1.0">
	<simul_timestep>0</simul_timestep>
	<include file="pillars.xml" />
	<walls>
		<wallThickness>0.1</wallThickness>
		<shape>
		<pt>-4 -7</pt> <pt>14 -7</pt>
		<pt>14 -7</pt> <pt>14 7</pt>
		<pt>14 7</pt> <pt>-4 7</pt>
		<pt>-4 7</pt> <pt>-4 -7</pt>
		</shape>
	</walls>
	<block class="pillar_r04"><init_pose>9.15 0 0</init_pose></block>
	<include file="lab_robot.xml" />
</mvsim_world>
