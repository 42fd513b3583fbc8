workspace_parameters:
  max_corner: [1, 1, 1]
  min_corner: [-1, -1, -1]
  header:
    frame_id: ""
max_acceleration_scaling_factor: 0
planner_id: BKPIECEGood
group_name: panda_arm
num_planning_attempts: 2
max_velocity_scaling_factor: 0
allowed_planning_time: 60
goal_constraints:
  - joint_constraints:
      - joint_name: panda_joint1
        position: 0.4534448383669427
      - joint_name: panda_joint2
        position: 1.7628
      - position: 0.1941262264518609
        joint_name: panda_joint3
      - position: -0.8667848896139277
        joint_name: panda_joint4
      - joint_name: panda_joint5
        position: -0.3798524112731043
      - joint_name: panda_joint6
        position: 2.606927984171601
      - joint_name: panda_joint7
        position: -0.1898611792470702
start_state:
  joint_state:
    position: [0, -0.785, 0, -2.356, 0, 1.571, 0.785, 0.065, 0.065]
    name: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7, panda_finger_joint1, panda_finger_joint2]
  multi_dof_joint_state:
    transforms: [{rotation: [0, 0, 0, 1], translation: [0, 0, 0]}]
    twist: []
    wrench: []
    joint_names: [virtual_joint]