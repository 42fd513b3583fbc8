planner_id: BKPIECEGood
max_velocity_scaling_factor: 0
num_planning_attempts: 2
max_acceleration_scaling_factor: 0
goal_constraints:
  - joint_constraints:
      - joint_name: panda_joint1
        position: -0.5545218656333819
      - position: 0.4202507223196937
        joint_name: panda_joint2
      - joint_name: panda_joint3
        position: 0.3286814744796756
      - position: -1.977673518937082
        joint_name: panda_joint4
      - joint_name: panda_joint5
        position: 2.8973
      - position: 2.341192360593145
        joint_name: panda_joint6
      - joint_name: panda_joint7
        position: -2.31787312121598
workspace_parameters:
  header:
    frame_id: ""
  min_corner: [-1, -1, -1]
  max_corner: [1, 1, 1]
allowed_planning_time: 60
start_state:
  joint_state:
    name: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7, panda_finger_joint1, panda_finger_joint2]
    position: [0, -0.785, 0, -2.356, 0, 1.571, 0.785, 0.065, 0.065]
  multi_dof_joint_state:
    wrench: []
    transforms: [{rotation: [0, 0, 0, 1], translation: [0, 0, 0]}]
    joint_names: [virtual_joint]
    twist: []
group_name: panda_arm