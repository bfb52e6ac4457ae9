<!-- The TactilePose scene without its parts: physics options, rendering settings, lights, the
     skybox and the class of the overlay ghosts. envs/scene.py attaches the object
     (assets/<name>/object.xml) and the probe (envs/models/probe.xml), adds the ghosts and the
     cameras framed to the object and sets the timestep and the frame size from its SceneConfig.
     Gravity is off: the object is fixed and the probe is driven, so weight plays no role. -->
<mujoco model="tactile_pose">
  <compiler angle="radian"/>
  <option timestep="0.005" gravity="0 0 0" integrator="implicitfast"/>

  <visual>
    <global offwidth="640" offheight="480"/>
    <quality offsamples="0"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.35 0.35 0.35"/>
  </visual>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2" density="0"/>
    </default>
  </default>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.93 0.94 0.96"
             rgb2="0.7 0.74 0.8" width="64" height="64"/>
  </asset>

  <worldbody>
    <!-- No shadows: with nothing but the object in the scene they add little and halve the
         frame rate of CPU (llvmpipe) rendering. -->
    <light name="key_light" pos="0.6 -0.6 1.2" dir="-0.5 0.5 -1" directional="true"
           castshadow="false"/>
    <light name="fill_light" pos="-0.6 0.4 0.8" dir="0.6 -0.4 -0.8" directional="true"
           diffuse="0.35 0.35 0.35" castshadow="false"/>
  </worldbody>
</mujoco>
