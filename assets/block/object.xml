<mujoco model="object">
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2" density="0"/>
    </default>
    <default class="collision">
      <geom contype="1" conaffinity="1" group="3" condim="3" friction="0.3 0.005 0.0001" solref="0.01 1.0" density="0" rgba="0.5 0.5 0.5 0.5"/>
    </default>
  </default>
  <asset>
    <mesh name="visual" file="visual.obj"/>
    <mesh name="collision_000" file="collision_000.obj"/>
    <mesh name="collision_001" file="collision_001.obj"/>
  </asset>
  <worldbody>
    <geom name="visual" class="visual" type="mesh" mesh="visual"/>
    <geom name="collision_000" class="collision" type="mesh" mesh="collision_000"/>
    <geom name="collision_001" class="collision" type="mesh" mesh="collision_001"/>
  </worldbody>
</mujoco>
