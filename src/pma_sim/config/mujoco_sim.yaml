# Defaults of the `mujoco_sim` node (pma_sim).
# Generated from pma_sim/mujoco_sim_parameters.yaml by
# `python3 -m pma_description.param_schema --write`: edit the schema, not this file.
# A parameters file: copy it to override any of them (--params-file).
mujoco_sim:
  ros__parameters:
    # Plant YAML (how the rig differs from the nominal model); empty =
    # pma_sim/config/plant_rig.yaml (valve lag and delay, friction, joint stops;
    # pma_sim/config/plant_nominal.yaml is the controller's model itself)
    plant_file: ''
    # Shoulder parameters YAML; empty = pma_description's config/shoulder.yaml
    params_file: ''
    # Physics step rate (Hz)
    physics_rate_hz: 1000.0
    # realtime: step on the wall clock; lockstep: one control period per pressure command
    clock_mode: realtime
    # Lockstep: simulated time per command (s), a whole number of physics steps
    control_period_s: 0.002
    # Lockstep: joint_states subscribers to wait for before t = 0
    lockstep_wait_subscribers: 1
    # Lockstep: pma/pressure_command subscribers (the simulator's own included) to wait for before
    # t = 0; 0: none
    lockstep_wait_command_subscribers: 0
    # Lockstep: publish the last state again after this long without a command (wall s)
    lockstep_resend_s: 1.0
    # Stop at this simulated time and exit 0; 0 = run forever
    max_sim_time_s: 0.0
    # Valve pressure at start in every muscle (Pa); -1 = the pressure of each muscle's pretension_n
    # at the home pose
    initial_pressure_pa: -1.0
    # Best-effort QoS on the state and command topics
    best_effort_qos: false
    # Publish pma/markers (muscles coloured by pressure)
    publish_markers: true
    # pma/markers rate in simulated time (Hz)
    marker_rate_hz: 20.0
    # /diagnostics rate (wall Hz)
    diagnostics_rate_hz: 1.0
    # Realtime: most simulated time run at once after a stall; beyond it the lost time is dropped
    # and counted
    max_catch_up_s: 0.1
