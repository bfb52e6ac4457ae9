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
    <mesh name="collision_002" file="collision_002.obj"/>
    <mesh name="collision_003" file="collision_003.obj"/>
    <mesh name="collision_004" file="collision_004.obj"/>
    <mesh name="collision_005" file="collision_005.obj"/>
    <mesh name="collision_006" file="collision_006.obj"/>
    <mesh name="collision_007" file="collision_007.obj"/>
    <mesh name="collision_008" file="collision_008.obj"/>
    <mesh name="collision_009" file="collision_009.obj"/>
    <mesh name="collision_010" file="collision_010.obj"/>
    <mesh name="collision_011" file="collision_011.obj"/>
    <mesh name="collision_012" file="collision_012.obj"/>
    <mesh name="collision_013" file="collision_013.obj"/>
    <mesh name="collision_014" file="collision_014.obj"/>
    <mesh name="collision_015" file="collision_015.obj"/>
    <mesh name="collision_016" file="collision_016.obj"/>
    <mesh name="collision_017" file="collision_017.obj"/>
    <mesh name="collision_018" file="collision_018.obj"/>
    <mesh name="collision_019" file="collision_019.obj"/>
    <mesh name="collision_020" file="collision_020.obj"/>
    <mesh name="collision_021" file="collision_021.obj"/>
    <mesh name="collision_022" file="collision_022.obj"/>
    <mesh name="collision_023" file="collision_023.obj"/>
    <mesh name="collision_024" file="collision_024.obj"/>
    <mesh name="collision_025" file="collision_025.obj"/>
    <mesh name="collision_026" file="collision_026.obj"/>
    <mesh name="collision_027" file="collision_027.obj"/>
    <mesh name="collision_028" file="collision_028.obj"/>
    <mesh name="collision_029" file="collision_029.obj"/>
    <mesh name="collision_030" file="collision_030.obj"/>
    <mesh name="collision_031" file="collision_031.obj"/>
    <mesh name="collision_032" file="collision_032.obj"/>
    <mesh name="collision_033" file="collision_033.obj"/>
    <mesh name="collision_034" file="collision_034.obj"/>
    <mesh name="collision_035" file="collision_035.obj"/>
    <mesh name="collision_036" file="collision_036.obj"/>
    <mesh name="collision_037" file="collision_037.obj"/>
    <mesh name="collision_038" file="collision_038.obj"/>
    <mesh name="collision_039" file="collision_039.obj"/>
    <mesh name="collision_040" file="collision_040.obj"/>
    <mesh name="collision_041" file="collision_041.obj"/>
    <mesh name="collision_042" file="collision_042.obj"/>
    <mesh name="collision_043" file="collision_043.obj"/>
    <mesh name="collision_044" file="collision_044.obj"/>
    <mesh name="collision_045" file="collision_045.obj"/>
  </asset>
  <worldbody>
    <geom name="visual" class="visual" type="mesh" mesh="visual"/>
    <geom name="collision_000" class="collision" type="mesh" mesh="collision_000"/>
    <geom name="collision_001" class="collision" type="mesh" mesh="collision_001"/>
    <geom name="collision_002" class="collision" type="mesh" mesh="collision_002"/>
    <geom name="collision_003" class="collision" type="mesh" mesh="collision_003"/>
    <geom name="collision_004" class="collision" type="mesh" mesh="collision_004"/>
    <geom name="collision_005" class="collision" type="mesh" mesh="collision_005"/>
    <geom name="collision_006" class="collision" type="mesh" mesh="collision_006"/>
    <geom name="collision_007" class="collision" type="mesh" mesh="collision_007"/>
    <geom name="collision_008" class="collision" type="mesh" mesh="collision_008"/>
    <geom name="collision_009" class="collision" type="mesh" mesh="collision_009"/>
    <geom name="collision_010" class="collision" type="mesh" mesh="collision_010"/>
    <geom name="collision_011" class="collision" type="mesh" mesh="collision_011"/>
    <geom name="collision_012" class="collision" type="mesh" mesh="collision_012"/>
    <geom name="collision_013" class="collision" type="mesh" mesh="collision_013"/>
    <geom name="collision_014" class="collision" type="mesh" mesh="collision_014"/>
    <geom name="collision_015" class="collision" type="mesh" mesh="collision_015"/>
    <geom name="collision_016" class="collision" type="mesh" mesh="collision_016"/>
    <geom name="collision_017" class="collision" type="mesh" mesh="collision_017"/>
    <geom name="collision_018" class="collision" type="mesh" mesh="collision_018"/>
    <geom name="collision_019" class="collision" type="mesh" mesh="collision_019"/>
    <geom name="collision_020" class="collision" type="mesh" mesh="collision_020"/>
    <geom name="collision_021" class="collision" type="mesh" mesh="collision_021"/>
    <geom name="collision_022" class="collision" type="mesh" mesh="collision_022"/>
    <geom name="collision_023" class="collision" type="mesh" mesh="collision_023"/>
    <geom name="collision_024" class="collision" type="mesh" mesh="collision_024"/>
    <geom name="collision_025" class="collision" type="mesh" mesh="collision_025"/>
    <geom name="collision_026" class="collision" type="mesh" mesh="collision_026"/>
    <geom name="collision_027" class="collision" type="mesh" mesh="collision_027"/>
    <geom name="collision_028" class="collision" type="mesh" mesh="collision_028"/>
    <geom name="collision_029" class="collision" type="mesh" mesh="collision_029"/>
    <geom name="collision_030" class="collision" type="mesh" mesh="collision_030"/>
    <geom name="collision_031" class="collision" type="mesh" mesh="collision_031"/>
    <geom name="collision_032" class="collision" type="mesh" mesh="collision_032"/>
    <geom name="collision_033" class="collision" type="mesh" mesh="collision_033"/>
    <geom name="collision_034" class="collision" type="mesh" mesh="collision_034"/>
    <geom name="collision_035" class="collision" type="mesh" mesh="collision_035"/>
    <geom name="collision_036" class="collision" type="mesh" mesh="collision_036"/>
    <geom name="collision_037" class="collision" type="mesh" mesh="collision_037"/>
    <geom name="collision_038" class="collision" type="mesh" mesh="collision_038"/>
    <geom name="collision_039" class="collision" type="mesh" mesh="collision_039"/>
    <geom name="collision_040" class="collision" type="mesh" mesh="collision_040"/>
    <geom name="collision_041" class="collision" type="mesh" mesh="collision_041"/>
    <geom name="collision_042" class="collision" type="mesh" mesh="collision_042"/>
    <geom name="collision_043" class="collision" type="mesh" mesh="collision_043"/>
    <geom name="collision_044" class="collision" type="mesh" mesh="collision_044"/>
    <geom name="collision_045" class="collision" type="mesh" mesh="collision_045"/>
  </worldbody>
</mujoco>
