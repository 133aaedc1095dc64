# The `controller` node's parameters: the one source of their types, defaults,
# descriptions and validation (generate_parameter_library's schema;
# pma_description/param_schema.py).
# config/<node>.yaml and the README's table are generated from it:
# `python3 -m pma_description.param_schema --write`. SI units, radians.
controller:
  law:
    type: string
    default_value: fuzzy
    description: 'Control law: ctc (computed torque, Eq. 20) or fuzzy (fuzzy torque, Eq. 23-25)'
    validation:
      one_of<>:
      - [ctc, fuzzy]
  rate_hz:
    type: double
    default_value: 500.0
    description: Control rate in trigger 'timer' (node clock)
    read_only: true
    validation:
      bounds<>: [1.0, 5000.0]
  trigger:
    type: string
    default_value: timer
    description: 'timer: step at rate_hz; joint_states: answer each joint state with one command stamped
      with its stamp (lockstep, docs/interfaces.md)'
    read_only: true
    validation:
      one_of<>:
      - [timer, joint_states]
  # Gains for e = q_d - q (the paper's negative Eq. 21-22 map to positive values here).
  # kp = wn^2, kd = 2 zeta wn, zeta = 1.2, wn = 28.3 rad/s: the largest wn (rounded down) whose
  # phase margin stays >= 30 deg over the fuzzy +-30 % range behind the 5 ms + 6 ms the lag
  # compensation leaves (laws.design_gains; derivation and checks in laws.py).
  kp:
    type: double_array
    default_value: [800.0, 800.0, 800.0, 800.0, 800.0, 800.0]
    description: Proportional gain per joint (1/s^2), e = q_d - q; the paper's negative Eq. 21-22
      gains are their magnitudes here
    per_element: joint
    validation:
      element_bounds<>: [0.0, 100000.0]
  kd:
    type: double_array
    default_value: [68.0, 68.0, 68.0, 68.0, 68.0, 68.0]
    description: Derivative gain per joint (1/s)
    per_element: joint
    validation:
      element_bounds<>: [0.0, 10000.0]
  # Integral action (beyond the paper, both laws): ki = kp * wi, wi = 12.5 rad/s. On the
  # rigid model behind the valve lag with 15 % weaker muscles it stays stable up to about
  # 12000 and diverges at 20000 (test_closed_loop.py); 10000 keeps that margin. It removes the
  # torque error of a plant heavier and weaker than the model; 0 gives the paper's PD laws.
  ki:
    type: double_array
    default_value: [10000.0, 10000.0, 10000.0, 10000.0, 10000.0, 10000.0]
    description: 'Integral gain per joint (1/s^3) on the integral of e (beyond the paper; 0: the paper''s
      PD laws)'
    per_element: joint
    validation:
      element_bounds<>: [0.0, 1000000.0]
  integral_limit:
    type: double
    default_value: 0.02
    description: Anti-windup bound of the integral of e per joint (rad s)
    validation:
      bounds<>: [0.0, 10.0]
  fuzzy:
    # laws.derive_fuzzy_factors(kp, kd): ke = 6 / 1 deg, kec = ke / sqrt(kp),
    # sp = 0.3 kp / 3, sd = 0.3 kd / 3 (the fuzzy outputs move the gains by at most 30 %).
    ke:
      type: double_array
      default_value: [343.775, 343.775, 343.775, 343.775, 343.775, 343.775]
      description: 'Quantization factor per joint: error (rad) -> E (1/rad)'
      per_element: joint
      validation:
        element_bounds<>: [0.0, 1000000.0]
    kec:
      type: double_array
      default_value: [12.1543, 12.1543, 12.1543, 12.1543, 12.1543, 12.1543]
      description: 'Quantization factor per joint: error rate (rad/s) -> EC (s/rad)'
      per_element: joint
      validation:
        element_bounds<>: [0.0, 1000000.0]
    sp:
      type: double_array
      default_value: [80.0, 80.0, 80.0, 80.0, 80.0, 80.0]
      description: 'Output scale per joint: one fuzzy unit of dKp -> Kp change (1/s^2)'
      per_element: joint
      validation:
        element_bounds<>: [0.0, 100000.0]
    sd:
      type: double_array
      default_value: [6.8, 6.8, 6.8, 6.8, 6.8, 6.8]
      description: 'Output scale per joint: one fuzzy unit of dKd -> Kd change (1/s)'
      per_element: joint
      validation:
        element_bounds<>: [0.0, 10000.0]
  lag_compensation:
    # Lead (valve_lag_s s + 1) / (filter_s s + 1) on the pressure commands: cancels the valves'
    # first-order lag (identify it on the rig; 0 disables), leaving filter_s instead.
    valve_lag_s:
      type: double
      default_value: 0.03
      description: 'First-order valve lag (s) that a lead filter on the pressure commands cancels;
        0: no compensation'
      validation:
        bounds<>: [0.0, 1.0]
    filter_s:
      type: double
      default_value: 0.005
      description: Lag the lead filter leaves instead (s); its high-frequency gain is valve_lag_s
        / filter_s
      validation:
        bounds<>: [0.0005, 1.0]
  pressure_feedback:
    # Feedback of the measured pressures (pma/pressure) around the valves: they get
    # p + gain (p - p_measured). It works around whatever lag the valves have (one setting,
    # with valve_lag_s 0, tracks both ideal and 30 ms valves: pma_bringup
    # test_pressure_feedback.py); stable below 1 on ideal valves. 0: off, the default until
    # the experiment's figures are measured with it.
    gain:
      type: double
      default_value: 0.0
      description: 'Feedback of the measured pressures (pma/pressure) around the valves: they get
        p + gain (p - p_measured); 0: off. Stable below 1 on ideal valves'
      validation:
        bounds<>: [0.0, 0.95]
    timeout_s:
      type: double
      default_value: 0.05
      description: Measured pressures older than this (receipt, steady clock) are not fed back (s)
      validation:
        bounds<>: [0.001, 10.0]
  state_prediction:
    # A joint state reaches the controller after its stamp (the link, the sample-and-hold
    # between the sensor's and the controller's rates, a lost message). It is carried forward
    # over that age, at most max_age_s, with its velocity and the reference's acceleration
    # (pma_control/prediction.py). Lockstep steps at the state's own stamp: no change there.
    # Off by default: in process it widens the paper's law's margin for stamped state delay
    # on the nominal plant (12 -> 16 ms) but narrows the defaults' on the rig plant, whose
    # margin the lead filter's gain limits (12 -> 8 ms; pma_bringup delay_margin).
    max_age_s:
      type: double
      default_value: 0.0
      description: 'A joint state older than the step (its stamp) is carried forward over its age,
        at most this much (s), with its velocity and the reference''s acceleration; 0: off'
      validation:
        bounds<>: [0.0, 1.0]
  disturbance_observer:
    # The torque the rig adds to the command (a muscle's force curve and scale, friction, a
    # link's mass), estimated per joint through a first-order filter and subtracted
    # (pma_control/disturbance.py). Off by default: it does not hold the benchmark family's
    # rigs, and without the integral it costs the benchmark plant accuracy (README).
    bandwidth_hz:
      type: double
      default_value: 0.0
      description: 'Bandwidth (Hz) of the disturbance observer''s filter; 0: off'
      validation:
        bounds<>: [0.0, 50.0]
    delay_s:
      type: double
      default_value: 0.01
      description: The command's way to the joints (s) the observer waits before it counts a
        commanded torque as applied (the lead filter's lag, the valves' dead time, the link)
      validation:
        bounds<>: [0.0, 0.2]
    limit_nm:
      type: double_array
      default_value: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
      description: Bound of the estimated disturbance per joint (N m)
      per_element: joint
      validation:
        element_bounds<>: [0.0, 20.0]
  approach:
    # A reference that starts farther than threshold_rad (1 deg) from the arm (e.g. the arm on
    # its stops after the valves were vented) begins after a quintic move to its first point
    # whose peak speed is speed_rad_s (the paper's joint sines peak at 0.27 rad/s).
    speed_rad_s:
      type: double
      default_value: 0.25
      description: Peak joint speed (rad/s) of the approach from the arm's pose to a new reference's
        first point (a reference that starts away from the arm is re-timed after it)
      validation:
        bounds<>: [0.01, 2.0]
    threshold_rad:
      type: double
      default_value: 0.0175
      description: A reference whose first point is farther than this (any joint, rad) from the arm
        starts with an approach
      validation:
        bounds<>: [0.0, 1.0]
    # An approach starts from the arm's own velocity (clipped to speed_rad_s). During one,
    # kp x 0.72, kd x 0.85 (wn x 0.85) and no integral action: the vented arm then comes back
    # with up to 16 ms of added loop delay, where the full gains end in a limit cycle between
    # the stops (pma_bringup test_recovery.py); much softer (x 0.5) the frictionless arm of
    # pma_control's weaker-muscle closed loop falls (measured).
    gain_scale:
      type: double
      default_value: 0.85
      description: Natural-frequency scale of the gains during an approach (kp times its square, kd
        times it)
      validation:
        bounds<>: [0.05, 1.0]
    # A reference begins once the arm rests (every joint rate below start_rate_rad_s), at the
    # latest after start_wait_s; the pretension holds until then. Begun on the arm falling
    # while the valves were vented, with 16-20 ms of loop delay, the approach ended in a limit
    # cycle between the stops (pma_bringup test_recovery.py, test_hardware_launch.py).
    start_rate_rad_s:
      type: double
      default_value: 0.2
      description: 'A reference begins once every joint rate is below this (rad/s): the arm rests;
        the pretension holds until then'
      validation:
        bounds<>: [0.001, 10.0]
    start_wait_s:
      type: double
      default_value: 2.0
      description: A reference begins after this long (s) at the latest, whether or not the arm rests
      validation:
        bounds<>: [0.0, 60.0]
    # A tracking error beyond 3 deg (the experiments stay under 1 deg) pauses the reference
    # and approaches, from where the arm is, the point it paused at.
    recover_error_rad:
      type: double
      default_value: 0.0524
      description: A tracking error beyond this (any joint, rad) pauses the reference and approaches
        the point it paused at from where the arm is
      validation:
        bounds<>: [0.001, 1.0]
  # Rig calibration (beyond the paper): what the published models leave out, identified on the
  # rig from a recorded run by `pma-calibrate` (pma_bringup), which writes these keys into a
  # parameters file to pass after this one. Zeros and ones: uncalibrated, the paper's laws.
  friction:
    # Per ball-joint body axis (scapula x y z, humerus x y z): Coulomb c (N m, smoothed as
    # c tanh(w / velocity_rad_s)) and viscous b (N m s/rad), compensated at the reference
    # velocity qd_d + reference_gain * e (reference_gain 11.8 1/s = kp / kd).
    coulomb_nm:
      type: double_array
      default_value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      description: 'Coulomb friction per ball-joint body axis (scapula x y z, humerus x y z; N m),
        compensated at the reference velocity (rig calibration, pma-calibrate; 0: none)'
      per_element: axis
      validation:
        element_bounds<>: [0.0, 10.0]
    viscous_nm_s_rad:
      type: double_array
      default_value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      description: 'Viscous friction per ball-joint body axis (N m s/rad), compensated at the reference
        velocity (0: none)'
      per_element: axis
      validation:
        element_bounds<>: [0.0, 10.0]
    velocity_rad_s:
      type: double
      default_value: 0.01
      description: Smoothing velocity of the Coulomb term c tanh(w / v) (rad/s)
      validation:
        bounds<>: [0.0001, 1.0]
    reference_gain:
      type: double
      default_value: 11.8
      description: 'The friction is compensated at qd_d + this * e (1/s): a joint off a still reference
        gets the friction it must overcome'
      validation:
        bounds<>: [0.0, 1000.0]
  # Each muscle's force relative to the published Tondu-Lopez law (config/shoulder.yaml's
  # muscle order: 4 scapula, then 6 humerus muscles).
  muscle_force_scale:
    type: double_array
    default_value: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    description: Each muscle's force relative to the published force law (muscle order of the shoulder
      parameters; rig calibration, pma-calibrate)
    per_element: muscle
    validation:
      element_bounds<>: [0.05, 5.0]
  # the calibration run's: the muscles of a hinge told apart (excitation.py)
  excitation:
    co_contraction:
      type: double
      default_value: 0.0
      description: 'Amplitude of the co-contraction excitation, a fraction of the pretension that
        the allocation''s target tensions swing by (each muscle at its own period; the torque is
        unchanged); 0: off'
      validation:
        bounds<>: [0.0, 0.9]
    period_s:
      type: double
      default_value: 1.3
      description: Period of the first muscle's co-contraction swing (s); the others' are longer by
        an irrational step, so that no two swing together
      validation:
        bounds<>: [0.1, 60.0]
  # the published law has no threshold pressure; a rig's muscles do (muscles.py): calibrated
  muscle_threshold:
    rest_pa:
      type: double_array
      default_value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      description: Each muscle's threshold pressure at rest, below which it pulls nothing (Pa, muscle
        order of the shoulder parameters; rig calibration, pma-calibrate)
      per_element: muscle
      validation:
        element_bounds<>: [0.0, 400000.0]
    per_contraction_pa:
      type: double_array
      default_value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      description: Each muscle's rise of the threshold pressure per unit of contraction (Pa; 1e6 is
        10 kPa per percent)
      per_element: muscle
      validation:
        element_bounds<>: [0.0, 20000000.0]
  # 0: the shoulder model's pretension_n (config/shoulder.yaml)
  pretension_n:
    type: double
    default_value: 0.0
    description: 'Tension (N) held before a reference and aimed at by the allocation; 0: the shoulder
      model''s pretension_n'
    validation:
      bounds<>: [0.0, 1000.0]
  allocation_solver:
    type: string
    default_value: active_set
    description: 'Muscle force allocation QP solver: active_set (exact, fast) or proxsuite'
    validation:
      one_of<>:
      - [active_set, proxsuite]
  joint_state_timeout_s:
    type: double
    default_value: 0.1
    description: Joint states older than this are stale (s)
    validation:
      bounds<>: [0.001, 60.0]
  best_effort_qos:
    type: bool
    default_value: false
    description: Best-effort QoS on joint_states and the command topics
    read_only: true
  # empty: pma_description's installed shoulder.yaml
  params_file:
    type: string
    default_value: ''
    description: 'Shoulder parameters YAML; empty: pma_description''s default'
    read_only: true
  diagnostics_period_s:
    type: double
    default_value: 1.0
    description: Period of /diagnostics (steady clock, s)
    read_only: true
    validation:
      bounds<>: [0.01, 60.0]
