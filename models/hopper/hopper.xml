<!-- hopsim spring hopper. Body frame: x forward, y left, z up; origin = nominal centre of mass (CoG)
     of the whole rover with the foot latched. Values here are the defaults for Θ = 45°, 1.5 kg;
     hopsim.robot.world.build_world recomputes the launch-geometry positions, masses and contact
     parameters from RoverConfig / CameraConfig / PhysicsConfig (see README.md). -->
<mujoco model="hopper">
  <compiler angle="radian" autolimits="true"/>
  <!-- elliptic friction cones: the pyramidal default is weaker along its diagonals (mu/sqrt2), so the
       foot slipped during the push at some headings (up to 0.2 m/s lost at a 41 deg launch) -->
  <option timestep="0.002" gravity="0 0 -1.62" integrator="implicitfast" cone="elliptic"/>

  <default>
    <!-- Rover geoms: collide with the world only (contype 2 & conaffinity 1); priority 1 so that the
         rover's friction / solref / solimp decide every ground contact. -->
    <default class="rover">
      <geom contype="2" conaffinity="1" priority="1" condim="3" friction="0.8 0.005 0.0001"
            solref="-20000 -262" solimp="0.9999 0.9999 0.001 0.5 2" rgba="0.75 0.75 0.78 1"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" mass="0" rgba="0.3 0.3 0.32 1"/>
    </default>
  </default>

  <worldbody>
    <body name="rover" pos="0 0 0.07">
      <freejoint name="rover_free"/>
      <!-- Shell mass = total - wheel - foot, offset (ballast) so that the whole rover's CoG is at the
           origin, on the spring axis. The spherical shell's centre is 8 cm above the CoG: a rover
           resting on its shell rolls back onto its feet (weeble), so a tumbling landing recovers. -->
      <inertial pos="-0.00379 0 0.00492" mass="1.32" diaginertia="0.00825 0.00825 0.00825"/>
      <geom name="shell" class="rover" type="sphere" size="0.125" pos="0 0 0.08" mass="0"/>
      <site name="cog" pos="0 0 0" size="0.005" rgba="1 0 0 1" group="3"/>
      <site name="imu" pos="0 0 0" size="0.005" rgba="0 1 0 1" group="3"/>
      <!-- On the shell's front, looking forward pitched 30° down: every ray has a forward component and
           every rover part lies behind the camera, so the rover never appears in the image. -->
      <camera name="body_cam" pos="0.128 0 0.08" xyaxes="0 -1 0 0.5 0 0.866025" fovy="100"/>
      <geom name="leg" class="visual" type="capsule" size="0.006" fromto="0 0 0 -0.05 0 -0.05"/>

      <!-- Launcher foot: slide joint along -d (d = launch direction), latched at q = 0 with the spring
           preloaded by springref = compression. The foot origin Q (midpoint of the two spike contact
           points) lies on the spring axis through the CoG: the thrust makes no torque. -->
      <body name="foot" pos="-0.05 0 -0.05">
        <joint name="spring" type="slide" axis="-0.707107 0 -0.707107" range="0 0.08"
               stiffness="30000" springref="0" damping="0.5" armature="0"/>
        <inertial pos="0 0 0" mass="0.08" diaginertia="2e-5 2e-5 2e-5"/>
        <!-- two spherical spikes: well-defined point contacts; their midpoint is the contact point Q -->
        <geom name="foot_pad_l" class="rover" type="sphere" size="0.01" pos="0 0.05 0.01" friction="1.5 0.005 0.0001" mass="0"/>
        <geom name="foot_pad_r" class="rover" type="sphere" size="0.01" pos="0 -0.05 0.01" friction="1.5 0.005 0.0001" mass="0"/>
        <geom name="foot_pad" class="visual" type="capsule" size="0.008 0.05" pos="0 0 0.01" quat="0.707107 0.707107 0 0"/>
      </body>

      <!-- Turning wheel under the front: axle along body x, rolls sideways, pivots the rover about the foot. -->
      <body name="wheel_link" pos="0.09 0 -0.025">
        <joint name="wheel" type="hinge" axis="1 0 0" damping="0.002" armature="0.001"/>
        <inertial pos="0 0 0" mass="0.1" diaginertia="3e-5 2.5e-5 2.5e-5"/>
        <!-- spherical tyre: a single contact right below the axle whatever the ground -->
        <geom name="wheel_geom" class="rover" type="sphere" size="0.025" friction="1.5 0.005 0.0001" mass="0"
              rgba="0.15 0.15 0.15 1"/>
        <geom name="wheel_hub" class="visual" type="cylinder" size="0.026 0.01" quat="0.707107 0 0.707107 0"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- The latch: holds the preloaded foot at q = 0 (stiff: it carries the full spring force). -->
    <joint name="latch" joint1="spring" polycoef="0 0 0 0 0" solref="0.004 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>

  <actuator>
    <!-- Position servo on the wheel: holds it as a brake at rest, turns by moving the set point. -->
    <position name="wheel_motor" joint="wheel" kp="10" kv="0.02" forcerange="-0.5 0.5"/>
  </actuator>

  <sensor>
    <accelerometer name="imu_acc" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <subtreecom name="cog_pos" body="rover"/>
    <subtreelinvel name="cog_vel" body="rover"/>
  </sensor>
</mujoco>
