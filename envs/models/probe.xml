<!-- The probe finger of TactilePose (Menagerie style: classes "visual", group 2, no contact, and
     "collision", group 3). Attached to the scene by envs/scene.py, whose attachment frame is the
     mocap base (the ray origin, +z along the ray); envs/scene.py sets the sizes, the travel and
     the drive from its SceneConfig (the values here are its defaults). -->
<mujoco model="probe">
  <compiler angle="radian"/>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2" density="0"/>
    </default>
    <default class="collision">
      <geom contype="1" conaffinity="1" group="3" condim="3" friction="0.3 0.005 0.0001"
            solref="0.01 1" density="0"/>
    </default>
  </default>

  <worldbody>
    <!-- A flange at the back of the shaft (visual): size 2.5 r x 0.5 r, 0.2 m + r behind. -->
    <geom name="base_visual" class="visual" type="cylinder" size="0.01 0.002" pos="0 0 -0.204"
          rgba="0.55 0.55 0.6 1"/>
    <body name="finger">
      <inertial pos="0 0 0" mass="0.01" diaginertia="1e-06 1e-06 1e-06"/>
      <!-- Travel along the ray (m); the drive's setpoint stays in [0, travel_limit]. -->
      <joint name="slide" type="slide" axis="0 0 1" limited="true" range="-0.01 1.01"/>
      <!-- The only collision geom: the spherical tip (radius r). -->
      <geom name="tip" class="collision" type="sphere" size="0.004" rgba="0.95 0.65 0.1 1"/>
      <geom name="tip_visual" class="visual" type="sphere" size="0.004" rgba="0.95 0.65 0.1 1"/>
      <!-- The shaft trails along the ray inside the tip's swept volume: visual only. -->
      <geom name="shaft" class="visual" type="capsule" fromto="0 0 -0.2 0 0 -0.004"
            size="0.0024" rgba="0.55 0.55 0.6 1"/>
    </body>
  </worldbody>

  <actuator>
    <!-- Integrated-velocity servo: ctrl = setpoint speed (m/s), activation = setpoint travel (m),
         critically damped. -->
    <intvelocity name="drive" joint="slide" kp="100" dampratio="1" ctrlrange="-1 1"
                 actrange="0 1"/>
  </actuator>
</mujoco>
