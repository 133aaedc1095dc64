# The real rig: wall clock everywhere. The bridge's backends and calibration are rig-specific:
# give them in an overrides file (hardware.launch.yaml overrides:=my_rig.yaml).
/**:
  ros__parameters:
    use_sim_time: false
