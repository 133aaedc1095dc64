# The real rig: wall clock everywhere. One section per node of hardware.launch.yaml; only what
# differs from each package's own defaults is set here. The bridge's backends and calibration
# are rig-specific: give them in an overrides file (hardware.launch.yaml overrides:=my_rig.yaml).
/**:
  ros__parameters:
    use_sim_time: false
recorder:
  ros__parameters: {}
description_publisher:
  ros__parameters: {}
planner:
  ros__parameters: {}
controller:
  ros__parameters: {}
bridge:
  ros__parameters: {}
