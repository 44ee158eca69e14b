<!--
  REMUS 100 for MuJoCo: the vehicle only, laid out as models/bluerov2_heavy/bluerov2_heavy.xml
  is (a free body with one inertial, a capsule named "hull", actuator sites, the five sensors
  the loop reads at the body origin, a centre-of-buoyancy site, one gain-0 actuator per
  actuator site), for the `fossen` force-law family. Its coefficients are in vehicle.toml
  beside it, from Fossen's PythonVehicleSimulator (PVS) remus100.py @c717e073.

  Frames (docs/frames.md): MuJoCo world NWU, body FLU, the FRD body frame of vehicle.toml turned
  by 180 deg about x: a vehicle.toml vector (x, y, z) is (x, -y, -z) here. The body origin is
  PVS's CO, the centre of the hull and of buoyancy; the CG is 2 cm below it.

  Mass, centre of gravity and inertia equal vehicle.toml's (a spheroid of 1.6 m by 0.19 m full
  of sea water: 31.03 kg); each actuator site is at its vehicle.toml position with its z axis
  along the fin's rotation axis or the propeller's: sim/dynamics/fossen_data.py refuses a file
  where the two disagree.

  - The "hull" capsule (the one collision geom, which the clearance reads) is 1.6 m long
    overall and 0.19 m across (radius 0.095 m, half-length 0.705 m between the caps' centres):
    decision, the capsule that has the hull's length and diameter; the visual hull is the
    spheroid PVS's mass and added mass are of.
  - The fins are drawn as thin boxes at the tail (visual; decision: 0.1 x 0.07 m each, two per
    pair, the pair's area about twice PVS's S_fin = 0.00665 m^2 per fin), the propeller as a
    disc of its 0.14 m diameter.
  - Actuators: gain 0, each carries its command (rad for a fin, rev/s for the propeller); the
    fossen force law turns the servos' positions into forces. Not control-limited: PVS limits
    the fins' angles and the propeller's speed where they act, not the commands.
  - Gravity is -9.81 m/s^2, PVS's g.
-->
<mujoco model="remus100">
  <compiler angle="radian" autolimits="true"/>

  <!-- density and viscosity 0: the hydrodynamics come from the fossen force law. -->
  <option timestep="0.02" integrator="RK4" gravity="0 0 -9.81" density="0" viscosity="0"/>

  <default>
    <default class="remus100">
      <geom mass="0" rgba="0.95 0.75 0.1 1"/>
      <site group="4" rgba="0.2 0.8 0.2 1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="collision">
        <geom group="3" condim="3" friction="0.3 0.005 0.0001"/>
      </default>
      <default class="actuator_site">
        <site type="sphere" size="0.02" group="4" rgba="0.9 0.2 0.2 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="remus100" childclass="remus100" pos="0 0 -1">
      <freejoint name="remus100_free"/>
      <inertial pos="0 0 -0.02" mass="31.029384975800244"
                diaginertia="0.11201607976263889 4.027769316783751 4.027769316783751"/>
      <geom name="hull" class="collision" type="capsule" fromto="-0.705 0 0 0.705 0 0"
            size="0.095" group="1"/>
      <geom name="spheroid" class="visual" type="ellipsoid" size="0.8 0.095 0.095"/>
      <geom name="nose" class="visual" type="sphere" pos="0.72 0 0" size="0.03"
            rgba="0.1 0.1 0.1 1"/>
      <geom name="rudder_top" class="visual" type="box" pos="-0.72 0 0.1" size="0.05 0.003 0.035"
            rgba="0.15 0.15 0.15 1"/>
      <geom name="rudder_bottom" class="visual" type="box" pos="-0.72 0 -0.1"
            size="0.05 0.003 0.035" rgba="0.15 0.15 0.15 1"/>
      <geom name="stern_port" class="visual" type="box" pos="-0.72 0.1 0" size="0.05 0.035 0.003"
            rgba="0.15 0.15 0.15 1"/>
      <geom name="stern_starboard" class="visual" type="box" pos="-0.72 -0.1 0"
            size="0.05 0.035 0.003" rgba="0.15 0.15 0.15 1"/>
      <geom name="propeller_disc" class="visual" type="cylinder" pos="-0.81 0 0" zaxis="1 0 0"
            size="0.07 0.005" rgba="0.3 0.3 0.3 0.8"/>

      <!-- Actuators (vehicle.toml [[fins]], [[propellers]]): a fin's site z axis is its
           rotation axis (a positive angle turns the leading edge about it, right-handed), the
           propeller's the direction it pushes. -->
      <site name="rudder" class="actuator_site" pos="-0.8 0 0" zaxis="0 0 1"/>
      <site name="stern_planes" class="actuator_site" pos="-0.8 0 0" zaxis="0 -1 0"/>
      <site name="propeller" class="actuator_site" pos="-0.8 0 0" zaxis="1 0 0"/>

      <!-- Sensors at the body origin (PVS's CO, whose position eta is). -->
      <site name="imu" size="0.02"/>
      <site name="dvl" size="0.02"/>
      <site name="depth" size="0.02"/>
      <site name="cob" pos="0 0 0" size="0.015" rgba="0.2 0.2 0.9 1"/>
    </body>
  </worldbody>

  <actuator>
    <general name="rudder" site="rudder" gainprm="0" biasprm="0 0 0" ctrllimited="false"/>
    <general name="stern_planes" site="stern_planes" gainprm="0" biasprm="0 0 0"
             ctrllimited="false"/>
    <general name="propeller" site="propeller" gainprm="0" biasprm="0 0 0" ctrllimited="false"/>
  </actuator>

  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <framepos name="depth_pressure" objtype="site" objname="depth"/>
    <velocimeter name="dvl_velocity" site="dvl"/>
    <framequat name="compass_quat" objtype="site" objname="imu"/>
  </sensor>

  <keyframe>
    <!-- At rest 1 m deep, level, actuators at zero: an equilibrium (W = B, the CG below). -->
    <key name="rest" qpos="0 0 -1 1 0 0 0" qvel="0 0 0 0 0 0" ctrl="0 0 0"/>
  </keyframe>
</mujoco>
