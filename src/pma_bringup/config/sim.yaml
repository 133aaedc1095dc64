# The simulated graph in lockstep (docs/interfaces.md, "Clock modes and lockstep protocol").
# Only what differs from each package's own defaults (its config/<node>.yaml) is set here.
/**:
  ros__parameters:
    use_sim_time: true
controller:
  ros__parameters:
    trigger: joint_states
mujoco_sim:
  ros__parameters:
    clock_mode: lockstep
