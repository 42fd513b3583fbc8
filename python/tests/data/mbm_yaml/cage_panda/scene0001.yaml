robot_state:
  joint_state:
    position: [0, 0, 0, 0, 0, 0, 0, 0, 0]
    name: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7, panda_finger_joint1, panda_finger_joint2]
  multi_dof_joint_state:
    twist: []
    transforms: [{translation: [0, 0, 0], rotation: [0, 0, 0, 1]}]
    joint_names: [virtual_joint]
    wrench: []
name: ""
robot_model_name: panda
world:
  collision_objects:
    - primitive_poses:
        - position: [0.7444402652852363, -0.1411031622851692, 0.2599367587044526]
          orientation: [0, 0, -0.03996434360673529, 0.999201106504633]
      id: Cube1
      primitives:
        - type: box
          dimensions: [0.07000000000000001, 0.07000000000000001, 0.07000000000000001]
    - primitive_poses:
        - orientation: [0, 0, -0.03996434360673529, 0.999201106504633]
          position: [0.7444402652852363, -0.1411031622851692, 0.1799367587044526]
      id: base
      primitives:
        - type: box
          dimensions: [0.7, 0.7, 0.04]
    - id: side_back
      primitive_poses:
        - position: [1.093322261153294, -0.1690558537319761, 0.5399367587044527]
          orientation: [0, 0, -0.03996434360673529, 0.999201106504633]
      primitives:
        - dimensions: [0.04, 0.7, 0.7]
          type: box
    - primitive_poses:
        - orientation: [0, 0, -0.03996434360673529, 0.999201106504633]
          position: [0.7942805504092445, -0.1450964039204273, 0.8899367587044525]
      id: side_cap
      primitives:
        - type: box
          dimensions: [0.65, 0.65, 0.04]
    - id: side_frontA
      primitives:
        - type: box
          dimensions: [0.04, 0.7, 0.04]
      primitive_poses:
        - orientation: [0, 0, -0.03996434360673529, 0.999201106504633]
          position: [0.3955582694171783, -0.1131504708383623, 0.3399367587044526]
    - primitive_poses:
        - position: [0.3955582694171783, -0.1131504708383623, 0.6399367587044525]
          orientation: [0, 0, -0.03996434360673529, 0.999201106504633]
      id: side_frontB
      primitives:
        - dimensions: [0.04, 0.7, 0.04]
          type: box
    - id: side_left
      primitives:
        - dimensions: [0.7, 0.04, 0.7]
          type: box
      primitive_poses:
        - position: [0.7164875738384294, -0.4899851581532272, 0.5399367587044527]
          orientation: [0, 0, -0.03996434360673529, 0.999201106504633]
    - id: side_right
      primitives:
        - type: box
          dimensions: [0.7, 0.04, 0.7]
      primitive_poses:
        - orientation: [0, 0, -0.03996434360673529, 0.999201106504633]
          position: [0.7723929567320432, 0.2077788335828888, 0.5399367587044527]
allowed_collision_matrix:
  entry_names: [panda_hand, panda_leftfinger, panda_link0, panda_link1, panda_link2, panda_link3, panda_link4, panda_link5, panda_link6, panda_link7, panda_rightfinger]
  entry_values:
    - [false, true, false, false, false, true, true, false, true, true, true]
    - [true, false, false, false, false, true, true, false, true, true, true]
    - [false, false, false, true, true, true, true, false, false, false, false]
    - [false, false, true, false, true, true, true, false, false, false, false]
    - [false, false, true, true, false, true, true, false, true, false, false]
    - [true, true, true, true, true, false, true, true, true, true, true]
    - [true, true, true, true, true, true, false, true, true, true, true]
    - [false, false, false, false, false, true, true, false, true, false, false]
    - [true, true, false, false, true, true, true, true, false, true, true]
    - [true, true, false, false, false, true, true, false, true, false, true]
    - [true, true, false, false, false, true, true, false, true, true, false]
fixed_frame_transforms:
  - transform:
      rotation: [0, 0, 0, 1]
      translation: [0, 0, 0]
    child_frame_id: world