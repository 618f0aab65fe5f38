<!--
  ringside: the MuJoCo model of a bout, for the cross-check of the Rapier contact world.

  ringside-physics fills the two placeholders from the same BodyModel the Rapier world uses
  (physics/src/mjcf.rs): every capsule of a fighter becomes one body with a free joint and one capsule
  geom along its local z axis (size = radius, half-length). Free joints rather than mocap bodies,
  because two mocap bodies never collide in MuJoCo; the cross-check only writes qpos and runs
  mj_kinematics + mj_collision, so there is no dynamics and gravity does not matter.
  contype/conaffinity: red 1/2, blue 2/1, so a fighter never collides with itself; the floor and the
  ring are for looking at (contype 0).
-->
<mujoco model="ringside-bout">
  <compiler angle="radian"/>
  <option timestep="0.01" gravity="0 -9.81 0"/>
  <size memory="8M"/>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>
  <default>
    <geom contype="0" conaffinity="0" margin="0" gap="0" condim="1"/>
  </default>
  <worldbody>
    <light pos="0 6 0" dir="0 -1 0"/>
    <!-- Y is up, as in ringside; the floor is the plane y = 0. -->
    <geom name="floor" type="plane" size="{{RING_HALF_SIDE}} {{RING_HALF_SIDE}} 0.05" zaxis="0 1 0" rgba="0.8 0.8 0.75 1"/>
{{RED}}
{{BLUE}}
  </worldbody>
</mujoco>
