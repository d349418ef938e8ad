<?xml version="1.0"?>
<!--
  A forest of circular pillars (r = 0.3 m): a staggered 4 x 4 lattice, 3.2 m apart, each pillar
  jittered by up to 0.5 m in x and y with MVSim's unifrnd(), so every seed is a different forest
  (scenario `seed:`). The jitter bound keeps every gap at least 1.6 m: always passable.
-->
<mvsim_world version="1.0">
	<simul_timestep>0</simul_timestep>
	<include file="pillars.xml" />
	<walls>
		<wallThickness>0.1</wallThickness>
		<shape>
		<pt>-3 -7.5</pt> <pt>18 -7.5</pt>
		<pt>18 -7.5</pt> <pt>18 7.5</pt>
		<pt>18 7.5</pt> <pt>-3 7.5</pt>
		<pt>-3 7.5</pt> <pt>-3 -7.5</pt>
		</shape>
	</walls>
	<for var="i" from="0" to="3">
		<for var="j" from="0" to="3">
			<block class="pillar_r03">
				<init_pose>$f{3.5+3.2*i+unifrnd(-0.5,0.5)} $f{-4.8+3.2*j+1.6*(i%2)+unifrnd(-0.5,0.5)} 0</init_pose>
			</block>
		</for>
	</for>
	<include file="lab_robot.xml" />
</mvsim_world>
