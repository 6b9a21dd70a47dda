<!-- Scalf-III hydraulic quadruped, simulation model of Table 1 (see README.md for every value). -->
<mujoco model="scalf3">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="scalf3">
      <joint damping="2" armature="0.05" frictionloss="0"/>
      <geom contype="0" conaffinity="0" group="2" density="0"/>
      <default class="abduction">
        <joint axis="1 0 0" range="-0.6 0.6"/>
        <motor ctrlrange="-800 800"/>
      </default>
      <default class="hip">
        <joint axis="0 1 0" range="-1.2 2.4"/>
        <motor ctrlrange="-1500 1500"/>
      </default>
      <default class="knee">
        <joint axis="0 1 0" range="-2.7 -0.35"/>
        <motor ctrlrange="-1500 1500"/>
      </default>
      <default class="foot">
        <geom type="sphere" size="0.03" contype="1" conaffinity="1" group="3" condim="3"
              friction="0.8 0.02 0.01" priority="1" solref="0.005 1" solimp="0.95 0.99 0.001"/>
      </default>
      <default class="link">
        <geom type="capsule" size="0.035" rgba="0.25 0.25 0.28 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="trunk" pos="0 0 0.7" childclass="scalf3">
      <freejoint name="root"/>
      <!-- 300 kg box 1.36 x 0.57 x 0.25 m; plant.com_offset moves this inertial at run time -->
      <inertial pos="0 0 0" mass="300" diaginertia="9.684375 47.795833 54.360833"/>
      <geom name="trunk" type="box" size="0.68 0.285 0.125" rgba="0.80 0.45 0.10 1"
            contype="1" conaffinity="1" group="2"/>
      <site name="imu" pos="0 0 0" size="0.02"/>
      <site name="cabin" pos="0.51 0.20 0.125" size="0.03" rgba="0.2 0.6 0.2 1"/>

      <body name="FL_hip" pos="0.6 0.22 0">
        <inertial pos="0 0.0225 0" mass="0.2" diaginertia="2e-4 2e-4 2e-4"/>
        <joint name="FL_hip_joint" class="abduction"/>
        <body name="FL_thigh" pos="0 0.045 0">
          <inertial pos="0 0 -0.2255" mass="0.5" diaginertia="8.5e-3 8.5e-3 2e-4"/>
          <joint name="FL_thigh_joint" class="hip"/>
          <geom class="link" fromto="0 0 0 0 0 -0.451"/>
          <body name="FL_calf" pos="0 0 -0.451">
            <inertial pos="0 0 -0.2025" mass="0.3" diaginertia="4.1e-3 4.1e-3 1e-4"/>
            <joint name="FL_calf_joint" class="knee"/>
            <geom class="link" fromto="0 0 0 0 0 -0.405" size="0.025"/>
            <geom name="FL_foot" class="foot" pos="0 0 -0.405"/>
            <site name="FL_foot" pos="0 0 -0.405" size="0.01"/>
          </body>
        </body>
      </body>

      <body name="FR_hip" pos="0.6 -0.22 0">
        <inertial pos="0 -0.0225 0" mass="0.2" diaginertia="2e-4 2e-4 2e-4"/>
        <joint name="FR_hip_joint" class="abduction"/>
        <body name="FR_thigh" pos="0 -0.045 0">
          <inertial pos="0 0 -0.2255" mass="0.5" diaginertia="8.5e-3 8.5e-3 2e-4"/>
          <joint name="FR_thigh_joint" class="hip"/>
          <geom class="link" fromto="0 0 0 0 0 -0.451"/>
          <body name="FR_calf" pos="0 0 -0.451">
            <inertial pos="0 0 -0.2025" mass="0.3" diaginertia="4.1e-3 4.1e-3 1e-4"/>
            <joint name="FR_calf_joint" class="knee"/>
            <geom class="link" fromto="0 0 0 0 0 -0.405" size="0.025"/>
            <geom name="FR_foot" class="foot" pos="0 0 -0.405"/>
            <site name="FR_foot" pos="0 0 -0.405" size="0.01"/>
          </body>
        </body>
      </body>

      <body name="RL_hip" pos="-0.6 0.22 0">
        <inertial pos="0 0.0225 0" mass="0.2" diaginertia="2e-4 2e-4 2e-4"/>
        <joint name="RL_hip_joint" class="abduction"/>
        <body name="RL_thigh" pos="0 0.045 0">
          <inertial pos="0 0 -0.2255" mass="0.5" diaginertia="8.5e-3 8.5e-3 2e-4"/>
          <joint name="RL_thigh_joint" class="hip"/>
          <geom class="link" fromto="0 0 0 0 0 -0.451"/>
          <body name="RL_calf" pos="0 0 -0.451">
            <inertial pos="0 0 -0.2025" mass="0.3" diaginertia="4.1e-3 4.1e-3 1e-4"/>
            <joint name="RL_calf_joint" class="knee"/>
            <geom class="link" fromto="0 0 0 0 0 -0.405" size="0.025"/>
            <geom name="RL_foot" class="foot" pos="0 0 -0.405"/>
            <site name="RL_foot" pos="0 0 -0.405" size="0.01"/>
          </body>
        </body>
      </body>

      <body name="RR_hip" pos="-0.6 -0.22 0">
        <inertial pos="0 -0.0225 0" mass="0.2" diaginertia="2e-4 2e-4 2e-4"/>
        <joint name="RR_hip_joint" class="abduction"/>
        <body name="RR_thigh" pos="0 -0.045 0">
          <inertial pos="0 0 -0.2255" mass="0.5" diaginertia="8.5e-3 8.5e-3 2e-4"/>
          <joint name="RR_thigh_joint" class="hip"/>
          <geom class="link" fromto="0 0 0 0 0 -0.451"/>
          <body name="RR_calf" pos="0 0 -0.451">
            <inertial pos="0 0 -0.2025" mass="0.3" diaginertia="4.1e-3 4.1e-3 1e-4"/>
            <joint name="RR_calf_joint" class="knee"/>
            <geom class="link" fromto="0 0 0 0 0 -0.405" size="0.025"/>
            <geom name="RR_foot" class="foot" pos="0 0 -0.405"/>
            <site name="RR_foot" pos="0 0 -0.405" size="0.01"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="FL_hip" joint="FL_hip_joint" class="abduction"/>
    <motor name="FL_thigh" joint="FL_thigh_joint" class="hip"/>
    <motor name="FL_calf" joint="FL_calf_joint" class="knee"/>
    <motor name="FR_hip" joint="FR_hip_joint" class="abduction"/>
    <motor name="FR_thigh" joint="FR_thigh_joint" class="hip"/>
    <motor name="FR_calf" joint="FR_calf_joint" class="knee"/>
    <motor name="RL_hip" joint="RL_hip_joint" class="abduction"/>
    <motor name="RL_thigh" joint="RL_thigh_joint" class="hip"/>
    <motor name="RL_calf" joint="RL_calf_joint" class="knee"/>
    <motor name="RR_hip" joint="RR_hip_joint" class="abduction"/>
    <motor name="RR_thigh" joint="RR_thigh_joint" class="hip"/>
    <motor name="RR_calf" joint="RR_calf_joint" class="knee"/>
  </actuator>

  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
    <jointpos name="FL_hip_q" joint="FL_hip_joint"/>
    <jointpos name="FL_thigh_q" joint="FL_thigh_joint"/>
    <jointpos name="FL_calf_q" joint="FL_calf_joint"/>
    <jointpos name="FR_hip_q" joint="FR_hip_joint"/>
    <jointpos name="FR_thigh_q" joint="FR_thigh_joint"/>
    <jointpos name="FR_calf_q" joint="FR_calf_joint"/>
    <jointpos name="RL_hip_q" joint="RL_hip_joint"/>
    <jointpos name="RL_thigh_q" joint="RL_thigh_joint"/>
    <jointpos name="RL_calf_q" joint="RL_calf_joint"/>
    <jointpos name="RR_hip_q" joint="RR_hip_joint"/>
    <jointpos name="RR_thigh_q" joint="RR_thigh_joint"/>
    <jointpos name="RR_calf_q" joint="RR_calf_joint"/>
    <jointvel name="FL_hip_dq" joint="FL_hip_joint"/>
    <jointvel name="FL_thigh_dq" joint="FL_thigh_joint"/>
    <jointvel name="FL_calf_dq" joint="FL_calf_joint"/>
    <jointvel name="FR_hip_dq" joint="FR_hip_joint"/>
    <jointvel name="FR_thigh_dq" joint="FR_thigh_joint"/>
    <jointvel name="FR_calf_dq" joint="FR_calf_joint"/>
    <jointvel name="RL_hip_dq" joint="RL_hip_joint"/>
    <jointvel name="RL_thigh_dq" joint="RL_thigh_joint"/>
    <jointvel name="RL_calf_dq" joint="RL_calf_joint"/>
    <jointvel name="RR_hip_dq" joint="RR_hip_joint"/>
    <jointvel name="RR_thigh_dq" joint="RR_thigh_joint"/>
    <jointvel name="RR_calf_dq" joint="RR_calf_joint"/>
    <jointactuatorfrc name="FL_hip_tau" joint="FL_hip_joint"/>
    <jointactuatorfrc name="FL_thigh_tau" joint="FL_thigh_joint"/>
    <jointactuatorfrc name="FL_calf_tau" joint="FL_calf_joint"/>
    <jointactuatorfrc name="FR_hip_tau" joint="FR_hip_joint"/>
    <jointactuatorfrc name="FR_thigh_tau" joint="FR_thigh_joint"/>
    <jointactuatorfrc name="FR_calf_tau" joint="FR_calf_joint"/>
    <jointactuatorfrc name="RL_hip_tau" joint="RL_hip_joint"/>
    <jointactuatorfrc name="RL_thigh_tau" joint="RL_thigh_joint"/>
    <jointactuatorfrc name="RL_calf_tau" joint="RL_calf_joint"/>
    <jointactuatorfrc name="RR_hip_tau" joint="RR_hip_joint"/>
    <jointactuatorfrc name="RR_thigh_tau" joint="RR_thigh_joint"/>
    <jointactuatorfrc name="RR_calf_tau" joint="RR_calf_joint"/>
  </sensor>
</mujoco>
