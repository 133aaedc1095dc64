# The simulated graph in lockstep (docs/interfaces.md, "Clock modes and lockstep protocol").
# One section per node of sim.launch.yaml; only what differs from each package's own defaults
# (its config/<node>.yaml) is set here. Per-run settings go in an overrides file
# (sim.launch.yaml overrides:=run.yaml), applied after this one.
/**:
  ros__parameters:
    use_sim_time: true
recorder:
  ros__parameters: {}
description_publisher:
  ros__parameters: {}
planner:
  ros__parameters: {}
controller:
  ros__parameters:
    trigger: joint_states
mujoco_sim:
  ros__parameters:
    clock_mode: lockstep
    # lockstep_wait_subscribers: from the launch argument of the same name (2: controller and
    # recorder; 1 with record:=false)
    # lockstep_wait_command_subscribers: from the launch argument of the same name (2: the
    # simulator and the recorder; 1 with record:=false)
