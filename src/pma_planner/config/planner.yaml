# Defaults of the `planner` node (pma_planner).
# Generated from pma_planner/planner_parameters.yaml by
# `python3 -m pma_description.param_schema --write`: edit the schema, not this file.
# A parameters file: copy it to override any of them (--params-file).
planner:
  ros__parameters:
    # Reference: joint_sine (paper Sec. 3.1.2), circle (Eq. 13/26) or excitation (every joint at
    # once, two sines each, for a rig calibration)
    scenario: circle
    # Inverse kinematics of the circle: ga (the paper's genetic algorithm) or dls (damped least
    # squares on Pinocchio's Jacobian)
    method: ga
    # Circle radius R (m); the paper: 0.05
    circle_radius_m: 0.05
    # Circle plane offset from the home end point along x (m); the paper: -0.015
    circle_offset_x_m: -0.015
    # Circle period 2 pi / w (s); the paper: 12
    period_s: 12.0
    # Joint-sine amplitude of beta and gamma on both hinges (rad); the paper: 10 deg. The
    # excitation's peak on every joint
    amplitude_rad: 0.17453292519943295
    # Joint-sine frequency (Hz); the paper: pi/2 rad/s = 0.25 Hz. The excitation's base frequency
    # (its sines: 1 to 3.7 times it)
    frequency_hz: 0.25
    # Length of the steady reference after the lead-in (s)
    duration_s: 12.0
    # Sample rate of the published trajectory (Hz)
    rate_hz: 100.0
    # Duration of the C2 lead-in from the home pose (s)
    lead_in_s: 2.0
    # Start with the paper's step onto the reference instead of the lead-in
    step_start: false
    # GA population size; the paper: 100
    population: 100
    # GA generation limit per sample; the paper: 241
    generations: 241
    # GA stops a sample when its best fitness improved by less than 1e-4 (mm/rad) over this many
    # generations
    stall_generations: 25
    # GA random seed (same seed, same plan)
    seed: 0
    # End-point residual (m) above which a target counts as unreachable and planning fails
    tolerance_m: 0.001
    # Fourier order rule: the smallest order whose fitted end-point error is within this on every
    # axis (m)
    fit_tolerance_m: 0.0001
    # Shoulder parameters YAML; empty: pma_description's default
    params_file: ''
    # Replay this trajectory CSV (as pma-plan writes it) instead of planning; empty: plan from the
    # settings above
    trajectory_file: ''
