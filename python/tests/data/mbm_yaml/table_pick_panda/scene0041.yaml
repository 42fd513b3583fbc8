fixed_frame_transforms:
  - transform:
      translation: [0, 0, 0]
      rotation: [0, 0, 0, 1]
    child_frame_id: world
robot_model_name: panda
robot_state:
  joint_state:
    name: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7, panda_finger_joint1, panda_finger_joint2]
    position: [0, 0, 0, 0, 0, 0, 0, 0, 0]
  multi_dof_joint_state:
    joint_names: [virtual_joint]
    twist: []
    transforms: [{rotation: [0, 0, 0, 1], translation: [0, 0, 0]}]
    wrench: []
world:
  collision_objects:
    - id: Can1
      primitives:
        - dimensions: [0.12, 0.03]
          type: cylinder
      primitive_poses:
        - orientation: [0, 0, 0.01736965620309399, 0.9998491361417413]
          position: [0.9209437423310887, 0.04541196265530581, 0.2237478717123436]
    - id: Cube
      primitives:
        - type: box
          dimensions: [0.25, 0.25, 0.25]
      primitive_poses:
        - orientation: [0, 0, 0.5602755864435797, 0.8283062641531228]
          position: [0.8703375801672784, 0.4465707511682526, 0.2737478717123435]
    - primitives:
        - type: cylinder
          dimensions: [0.35, 0.05]
      id: Object1
      primitive_poses:
        - orientation: [0, 0, -0.2335925483699797, 0.9723345727402779]
          position: [1.514963473640537, 0.1023414062970739, 0.2737478717123435]
    - primitives:
        - dimensions: [0.2, 0.02, 0.4]
          type: box
      primitive_poses:
        - position: [1.091582458603472, -0.1376836818774998, 0.3237478717123436]
          orientation: [0, 0, -0.5895014683984741, 0.8077673048323031]
      id: Object2
    - primitives:
        - type: box
          dimensions: [0.02, 0.2, 0.4]
      primitive_poses:
        - orientation: [0, 0, 0.3843277703347581, 0.9231967097804852]
          position: [0.7463335038368524, 0.2183926727377608, 0.3237478717123436]
      id: Object3
    - primitive_poses:
        - orientation: [0, 0, -0.1387992934381144, 0.9903205320203556]
          position: [0.7912788115492403, -0.2346736179254878, 0.3237478717123436]
      primitives:
        - type: box
          dimensions: [0.2, 0.05, 0.35]
      id: Object4
    - primitives:
        - dimensions: [0.2, 0.05, 0.35]
          type: box
      id: Object5
      primitive_poses:
        - position: [1.165937305484436, 0.1848415679693096, 0.3237478717123436]
          orientation: [0, 0, -0.6485047610215665, 0.7612105982790576]
    - id: table_leg_left_back
      primitive_poses:
        - orientation: [0, 0, 0.01736965620309399, 0.9998491361417413]
          position: [1.575039789282986, 0.9366986175780647, -0.2262521282876565]
      primitives:
        - dimensions: [0.05, 0.05, 0.7]
          type: box
    - primitive_poses:
        - position: [0.6755828582048905, 0.905437953228528, -0.2262521282876565]
          orientation: [0, 0, 0.01736965620309399, 0.9998491361417413]
      id: table_leg_left_front
      primitives:
        - dimensions: [0.05, 0.05, 0.7]
          type: box
    - id: table_leg_right_back
      primitives:
        - type: box
          dimensions: [0.05, 0.05, 0.7]
      primitive_poses:
        - position: [1.634087710832111, -0.7622755855694487, -0.2262521282876565]
          orientation: [0, 0, 0.01736965620309399, 0.9998491361417413]
    - primitive_poses:
        - position: [0.7346307797540153, -0.7935362499189853, -0.2262521282876565]
          orientation: [0, 0, 0.01736965620309399, 0.9998491361417413]
      primitives:
        - type: box
          dimensions: [0.05, 0.05, 0.7]
      id: table_leg_right_front
    - id: table_top
      primitive_poses:
        - position: [1.154835284518501, 0.07158118382953969, 0.1237478717123435]
          orientation: [0, 0, 0.01736965620309399, 0.9998491361417413]
      primitives:
        - dimensions: [1.2, 2, 0.04]
          type: box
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
name: ""