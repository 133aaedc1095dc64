# The real rig (wall clock) with the simulator shadowing it under namespace /twin (real-time
# clock mode, its default). One section per node of twin.launch.yaml; only what differs from
# each package's own defaults is set here.
/**:
  ros__parameters:
    use_sim_time: false
description_publisher:
  ros__parameters: {}
planner:
  ros__parameters: {}
controller:
  ros__parameters: {}
bridge:
  ros__parameters: {}
/twin/mujoco_sim:
  ros__parameters: {}
recorder:
  ros__parameters:
    topics:
    - joint_states
    - imu/scapula
    - imu/humerus
    - pma/pressure_command
    - pma/pressure
    - pma/tension_command
    - joint_torque_command
    - reference_trajectory
    - /diagnostics
    - robot_description
    - twin/joint_states
    - twin/imu/scapula
    - twin/imu/humerus
    - twin/pma/pressure
    - twin/sim/ground_truth/joint_states
    - twin/sim/ground_truth/end_point
    - twin/pma/markers
    - /twin/clock
