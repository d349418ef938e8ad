<mvsim_world version="1.0">
  <simul_timestep>0</simul_timestep>
  <walls>
    <shape><pt>-2 -5</pt><pt>12 -5</pt> <pt>12 -5</pt><pt>12 5</pt> <pt>12 5</pt><pt>-2 5</pt> <pt>-2 5</pt><pt>-2 -5</pt></shape>
  </walls>
  <element class="vertical_plane"><x0>6</x0><y0>-1</y0><x1>6</x1><y1>1</y1><thickness>0.2</thickness></element>
  <block:class name="pillar">
    <static>true</static>
    <shape><pt>-0.3 -0.3</pt><pt>0.3 -0.3</pt><pt>0.3 0.3</pt><pt>-0.3 0.3</pt></shape>
  </block:class>
  <for var="i" from="1" to="3">
    <block class="pillar"><init_pose>$f{unifrnd(2,9)} $f{unifrnd(-3,3)} 0</init_pose></block>
  </for>
  <include file="../../worlds/mvsim/definitions/small_robot.vehicle.xml"/>
  <vehicle name="r1" class="small_robot">
    <init_pose>0 0 0</init_pose>
    <include file="../../worlds/mvsim/definitions/lidar2d.sensor.xml" sensor_x="0.5" sensor_y="0" sensor_z="0.61" sensor_yaw="0" sensor_name="laser1"/>
  </vehicle>
</mvsim_world>
