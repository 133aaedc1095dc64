# Defaults of the planner node and of pma-plan (the only place they are written). SI units.
planner:
  ros__parameters:
    scenario: circle
    method: ga
    circle_radius_m: 0.05          # Eq. 13/26: R = 50 mm
    circle_offset_x_m: -0.015      # Eq. 13/26: px = px0 - 15 mm
    period_s: 12.0                 # Sec. 4.2
    amplitude_rad: 0.17453292519943295   # Sec. 3.1.2: 10 deg
    frequency_hz: 0.25             # Sec. 3.1.2: sin(pi/2 t)
    duration_s: 12.0               # one circle period
    rate_hz: 100.0
    lead_in_s: 2.0
    step_start: false
    population: 100                # Sec. 2.3
    generations: 241               # Sec. 2.3
    stall_generations: 25
    seed: 0
    tolerance_m: 0.001
    fit_tolerance_m: 0.0001
    params_file: ""
    trajectory_file: ""             # replay a pma-plan CSV instead of planning
