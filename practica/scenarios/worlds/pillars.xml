<!--
  Static circular pillars, as regular octagons (MVSim refuses polygons of more than 8 vertices;
  numbers inside <pt> are not expanded, hence one class per radius).
-->
<block:class name="pillar_r03">
	<static>true</static>
	<zmin>0.0</zmin> <zmax>1.0</zmax>
	<shape>
		<pt> 0.2772  0.1148</pt> <pt> 0.1148  0.2772</pt> <pt>-0.1148  0.2772</pt> <pt>-0.2772  0.1148</pt>
		<pt>-0.2772 -0.1148</pt> <pt>-0.1148 -0.2772</pt> <pt> 0.1148 -0.2772</pt> <pt> 0.2772 -0.1148</pt>
	</shape>
</block:class>
<block:class name="pillar_r04">
	<static>true</static>
	<zmin>0.0</zmin> <zmax>1.0</zmax>
	<shape>
		<pt> 0.3696  0.1531</pt> <pt> 0.1531  0.3696</pt> <pt>-0.1531  0.3696</pt> <pt>-0.3696  0.1531</pt>
		<pt>-0.3696 -0.1531</pt> <pt>-0.1531 -0.3696</pt> <pt> 0.1531 -0.3696</pt> <pt> 0.3696 -0.1531</pt>
	</shape>
</block:class>
