# The `mujoco_sim` node's parameters: the one source of their types, defaults,
# descriptions and validation (generate_parameter_library's schema;
# pma_description/param_schema.py).
# config/<node>.yaml and the README's table are generated from it:
# `python3 -m pma_description.param_schema --write`. SI units, radians.
mujoco_sim:
  plant_file:
    type: string
    default_value: ''
    description: Plant YAML (how the rig differs from the nominal model); empty = pma_sim/config/plant_rig.yaml
      (valve lag and delay, friction, joint stops; pma_sim/config/plant_nominal.yaml is the controller's
      model itself)
    read_only: true
  params_file:
    type: string
    default_value: ''
    description: Shoulder parameters YAML; empty = pma_description's config/shoulder.yaml
    read_only: true
  physics_rate_hz:
    type: double
    default_value: 1000.0
    description: Physics step rate (Hz)
    read_only: true
    validation:
      bounds<>: [100.0, 10000.0]
  # realtime | lockstep
  clock_mode:
    type: string
    default_value: realtime
    description: 'realtime: step on the wall clock; lockstep: one control period per pressure command'
    read_only: true
    validation:
      one_of<>:
      - [realtime, lockstep]
  # lockstep: simulated time per pressure command
  control_period_s:
    type: double
    default_value: 0.002
    description: 'Lockstep: simulated time per command (s), a whole number of physics steps'
    read_only: true
    validation:
      bounds<>: [0.0001, 1.0]
  # joint_states subscribers to wait for before t = 0
  lockstep_wait_subscribers:
    type: int
    default_value: 1
    description: 'Lockstep: joint_states subscribers to wait for before t = 0'
    read_only: true
    validation:
      bounds<>: [0, 100]
  # pma/pressure_command subscribers to wait for before t = 0: the simulator's own, and a
  # recorder's, which subscribes once it has seen the controller's publisher (so its bag holds
  # the commands from t = 0)
  lockstep_wait_command_subscribers:
    type: int
    default_value: 0
    description: 'Lockstep: pma/pressure_command subscribers (the simulator''s own included) to
      wait for before t = 0; 0: none'
    read_only: true
    validation:
      bounds<>: [0, 100]
  # wall s without a command before the state is sent again
  lockstep_resend_s:
    type: double
    default_value: 1.0
    description: 'Lockstep: publish the last state again after this long without a command (wall s)'
    read_only: true
    validation:
      bounds<>: [0.01, 60.0]
  # 0 = run forever; else exit 0 at this simulated time
  max_sim_time_s:
    type: double
    default_value: 0.0
    description: Stop at this simulated time and exit 0; 0 = run forever
    read_only: true
    validation:
      bounds<>: [0.0, 1000000.0]
  # -1 = each muscle's pretension_n pressure at the home pose
  initial_pressure_pa:
    type: double
    default_value: -1.0
    description: Valve pressure at start in every muscle (Pa); -1 = the pressure of each muscle's
      pretension_n at the home pose
    read_only: true
    validation:
      bounds<>: [-1.0, 800000.0]
  best_effort_qos:
    type: bool
    default_value: false
    description: Best-effort QoS on the state and command topics
    read_only: true
  publish_markers:
    type: bool
    default_value: true
    description: Publish pma/markers (muscles coloured by pressure)
  # in simulated time
  marker_rate_hz:
    type: double
    default_value: 20.0
    description: pma/markers rate in simulated time (Hz)
    read_only: true
    validation:
      bounds<>: [0.1, 100.0]
  diagnostics_rate_hz:
    type: double
    default_value: 1.0
    description: /diagnostics rate (wall Hz)
    read_only: true
    validation:
      bounds<>: [0.1, 100.0]
  # realtime: most simulated time run at once after a stall
  max_catch_up_s:
    type: double
    default_value: 0.1
    description: 'Realtime: most simulated time run at once after a stall; beyond it the lost time
      is dropped and counted'
    read_only: true
    validation:
      bounds<>: [0.001, 10.0]
