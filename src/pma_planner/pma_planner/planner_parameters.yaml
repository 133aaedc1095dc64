# The `planner` node's parameters, pma-plan's defaults too: the one source of their types,
# defaults, descriptions and validation (generate_parameter_library's schema; pma_description/param_schema.py).
# config/<node>.yaml and the README's table are generated from it:
# `python3 -m pma_description.param_schema --write`. SI units, radians.
planner:
  scenario:
    type: string
    default_value: circle
    description: 'Reference: joint_sine (paper Sec. 3.1.2), circle (Eq. 13/26) or excitation (every
      joint at once, two sines each, for a rig calibration)'
    validation:
      one_of<>:
      - [joint_sine, circle, excitation]
  method:
    type: string
    default_value: ga
    description: 'Inverse kinematics of the circle: ga (the paper''s genetic algorithm) or dls (damped
      least squares on Pinocchio''s Jacobian)'
    validation:
      one_of<>:
      - [ga, dls]
  # Eq. 13/26: R = 50 mm
  circle_radius_m:
    type: double
    default_value: 0.05
    description: 'Circle radius R (m); the paper: 0.05'
    validation:
      bounds<>: [0.0001, 1.0]
  # Eq. 13/26: px = px0 - 15 mm
  circle_offset_x_m:
    type: double
    default_value: -0.015
    description: 'Circle plane offset from the home end point along x (m); the paper: -0.015'
    validation:
      bounds<>: [-0.5, 0.5]
  # Sec. 4.2
  period_s:
    type: double
    default_value: 12.0
    description: 'Circle period 2 pi / w (s); the paper: 12'
    validation:
      bounds<>: [0.1, 3600.0]
  # Sec. 3.1.2: 10 deg
  amplitude_rad:
    type: double
    default_value: 0.17453292519943295
    description: 'Joint-sine amplitude of beta and gamma on both hinges (rad); the paper: 10 deg.
      The excitation''s peak on every joint'
    validation:
      bounds<>: [0.0, 1.5]
  # Sec. 3.1.2: sin(pi/2 t)
  frequency_hz:
    type: double
    default_value: 0.25
    description: 'Joint-sine frequency (Hz); the paper: pi/2 rad/s = 0.25 Hz. The excitation''s base
      frequency (its sines: 1 to 3.7 times it)'
    validation:
      bounds<>: [0.001, 20.0]
  # one circle period
  duration_s:
    type: double
    default_value: 12.0
    description: Length of the steady reference after the lead-in (s)
    validation:
      bounds<>: [0.01, 36000.0]
  rate_hz:
    type: double
    default_value: 100.0
    description: Sample rate of the published trajectory (Hz)
    validation:
      bounds<>: [1.0, 2000.0]
  lead_in_s:
    type: double
    default_value: 2.0
    description: Duration of the C2 lead-in from the home pose (s)
    validation:
      bounds<>: [0.01, 600.0]
  step_start:
    type: bool
    default_value: false
    description: Start with the paper's step onto the reference instead of the lead-in
  # Sec. 2.3
  population:
    type: int
    default_value: 100
    description: 'GA population size; the paper: 100'
    validation:
      bounds<>: [4, 100000]
  # Sec. 2.3
  generations:
    type: int
    default_value: 241
    description: 'GA generation limit per sample; the paper: 241'
    validation:
      bounds<>: [1, 1000000]
  stall_generations:
    type: int
    default_value: 25
    description: GA stops a sample when its best fitness improved by less than 1e-4 (mm/rad) over
      this many generations
    validation:
      bounds<>: [1, 1000000]
  seed:
    type: int
    default_value: 0
    description: GA random seed (same seed, same plan)
    validation:
      bounds<>: [0, 2147483647]
  tolerance_m:
    type: double
    default_value: 0.001
    description: End-point residual (m) above which a target counts as unreachable and planning fails
    validation:
      bounds<>: [1.0e-07, 1.0]
  fit_tolerance_m:
    type: double
    default_value: 0.0001
    description: 'Fourier order rule: the smallest order whose fitted end-point error is within this
      on every axis (m)'
    validation:
      bounds<>: [1.0e-09, 1.0]
  params_file:
    type: string
    default_value: ''
    description: 'Shoulder parameters YAML; empty: pma_description''s default'
  # replay a pma-plan CSV instead of planning
  trajectory_file:
    type: string
    default_value: ''
    description: 'Replay this trajectory CSV (as pma-plan writes it) instead of planning; empty: plan
      from the settings above'
