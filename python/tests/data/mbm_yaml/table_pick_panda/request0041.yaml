max_velocity_scaling_factor: 0
group_name: panda_arm
planner_id: BKPIECEGood
goal_constraints:
  - joint_constraints:
      - joint_name: panda_joint1
        position: 0.5934507731913161
      - joint_name: panda_joint2
        position: 1.345513784670498
      - position: -1.075869606265065
        joint_name: panda_joint3
      - joint_name: panda_joint4
        position: -0.9418669502406796
      - position: -2.897127421024579
        joint_name: panda_joint5
      - position: 2.7800507906725
        joint_name: panda_joint6
      - position: 1.592682346967402
        joint_name: panda_joint7
num_planning_attempts: 2
start_state:
  multi_dof_joint_state:
    twist: []
    wrench: []
    joint_names: [virtual_joint]
    transforms: [{translation: [0, 0, 0], rotation: [0, 0, 0, 1]}]
  joint_state:
    name: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7, panda_finger_joint1, panda_finger_joint2]
    position: [0, -0.785, 0, -2.356, 0, 1.571, 0.785, 0.065, 0.065]
max_acceleration_scaling_factor: 0
workspace_parameters:
  min_corner: [-1, -1, -1]
  header:
    frame_id: ""
  max_corner: [1, 1, 1]
allowed_planning_time: 60