<!--
  ringside: the MuJoCo model of a `dynamic` bout, the cross-check of the Rapier bodies.

  ringside-physics fills the placeholders from the same BodyModel and DynamicParams as the Rapier world
  (physics/src/dynamic/mjcf.rs). Each fighter is a tree of 19 links, one per skeleton joint but the toe
  bases: the root (Hips) has a free joint, every other link a ball joint at its skeleton joint, placed at
  the skeleton's offset from its parent. A link carries the capsules that start at its joint, each with its
  de Leva share of the body mass (and a 10 oz glove on each hand): MuJoCo computes each capsule's inertia
  from its mass, as Rapier does. Each foot link also carries a massless sole that stands on the floor.
  Y is up, as in ringside; the floor is the plane y = 0.

  Collision bits (contype / conaffinity): red 1, blue 2, the floor 4, the ropes 8. A fighter's capsules
  accept the other fighter, the floor (not the foot capsules: the soles stand on it) and the ropes; the
  soles accept only the floor; so no fighter collides with itself. A ball joint's range is its group's target
  limit, a cone on its whole rotation (none at half a turn). The joints' damping is the PD law's
  (implicit in the implicitfast integrator, stable at any gain); the stiffness, the static torques and the
  residual root force are applied each step as forces (physics/src/dynamic/mujoco_world.rs).
-->
<mujoco model="ringside-dynamic">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{{TIMESTEP}}" gravity="0 -9.81 0" integrator="implicitfast"/>
  <size memory="32M"/>
  <default>
    <geom margin="0" gap="0" condim="3" solref="{{CONTACT_TIME_CONSTANT}} 1"/>
    <joint solreflimit="{{CONTACT_TIME_CONSTANT}} 1"/>
  </default>
  <worldbody>
    <light pos="0 6 0" dir="0 -1 0"/>
    <geom name="floor" type="plane" size="20 20 0.05" zaxis="0 1 0" contype="4" conaffinity="0" friction="{{FLOOR_FRICTION}} 0.005 0.0001" rgba="0.8 0.8 0.75 1"/>
{{ROPES}}
{{RED}}
{{BLUE}}
  </worldbody>
</mujoco>
