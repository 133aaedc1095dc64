# Defaults of the `controller` node (pma_control).
# Generated from pma_control/controller_parameters.yaml by
# `python3 -m pma_description.param_schema --write`: edit the schema, not this file.
# A parameters file: copy it to override any of them (--params-file).
controller:
  ros__parameters:
    # Control law: ctc (computed torque, Eq. 20) or fuzzy (fuzzy torque, Eq. 23-25)
    law: fuzzy
    # Control rate in trigger 'timer' (node clock)
    rate_hz: 500.0
    # timer: step at rate_hz; joint_states: answer each joint state with one command stamped with
    # its stamp (lockstep, docs/interfaces.md)
    trigger: timer
    # Proportional gain per joint (1/s^2), e = q_d - q; the paper's negative Eq. 21-22 gains are
    # their magnitudes here
    kp: [800.0, 800.0, 800.0, 800.0, 800.0, 800.0]
    # Derivative gain per joint (1/s)
    kd: [68.0, 68.0, 68.0, 68.0, 68.0, 68.0]
    # Integral gain per joint (1/s^3) on the integral of e (beyond the paper; 0: the paper's PD
    # laws)
    ki: [10000.0, 10000.0, 10000.0, 10000.0, 10000.0, 10000.0]
    # Anti-windup bound of the integral of e per joint (rad s)
    integral_limit: 0.02
    fuzzy:
      # Quantization factor per joint: error (rad) -> E (1/rad)
      ke: [343.775, 343.775, 343.775, 343.775, 343.775, 343.775]
      # Quantization factor per joint: error rate (rad/s) -> EC (s/rad)
      kec: [12.1543, 12.1543, 12.1543, 12.1543, 12.1543, 12.1543]
      # Output scale per joint: one fuzzy unit of dKp -> Kp change (1/s^2)
      sp: [80.0, 80.0, 80.0, 80.0, 80.0, 80.0]
      # Output scale per joint: one fuzzy unit of dKd -> Kd change (1/s)
      sd: [6.8, 6.8, 6.8, 6.8, 6.8, 6.8]
    lag_compensation:
      # First-order valve lag (s) that a lead filter on the pressure commands cancels; 0: no
      # compensation
      valve_lag_s: 0.03
      # Lag the lead filter leaves instead (s); its high-frequency gain is valve_lag_s / filter_s
      filter_s: 0.005
    pressure_feedback:
      # Feedback of the measured pressures (pma/pressure) around the valves: they get p + gain (p -
      # p_measured); 0: off. Stable below 1 on ideal valves
      gain: 0.0
      # Measured pressures older than this (receipt, steady clock) are not fed back (s)
      timeout_s: 0.05
    state_prediction:
      # A joint state older than the step (its stamp) is carried forward over its age, at most this
      # much (s), with its velocity and the reference's acceleration; 0: off
      max_age_s: 0.0
    disturbance_observer:
      # Bandwidth (Hz) of the disturbance observer's filter; 0: off
      bandwidth_hz: 0.0
      # The command's way to the joints (s) the observer waits before it counts a commanded torque
      # as applied (the lead filter's lag, the valves' dead time, the link)
      delay_s: 0.01
      # Bound of the estimated disturbance per joint (N m)
      limit_nm: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
    approach:
      # Peak joint speed (rad/s) of the approach from the arm's pose to a new reference's first
      # point (a reference that starts away from the arm is re-timed after it)
      speed_rad_s: 0.25
      # A reference whose first point is farther than this (any joint, rad) from the arm starts
      # with an approach
      threshold_rad: 0.0175
      # Natural-frequency scale of the gains during an approach (kp times its square, kd times it)
      gain_scale: 0.85
      # A reference begins once every joint rate is below this (rad/s): the arm rests; the
      # pretension holds until then
      start_rate_rad_s: 0.2
      # A reference begins after this long (s) at the latest, whether or not the arm rests
      start_wait_s: 2.0
      # A tracking error beyond this (any joint, rad) pauses the reference and approaches the point
      # it paused at from where the arm is
      recover_error_rad: 0.0524
    friction:
      # Coulomb friction per ball-joint body axis (scapula x y z, humerus x y z; N m), compensated
      # at the reference velocity (rig calibration, pma-calibrate; 0: none)
      coulomb_nm: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      # Viscous friction per ball-joint body axis (N m s/rad), compensated at the reference
      # velocity (0: none)
      viscous_nm_s_rad: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      # Smoothing velocity of the Coulomb term c tanh(w / v) (rad/s)
      velocity_rad_s: 0.01
      # The friction is compensated at qd_d + this * e (1/s): a joint off a still reference gets
      # the friction it must overcome
      reference_gain: 11.8
    # Each muscle's force relative to the published force law (muscle order of the shoulder
    # parameters; rig calibration, pma-calibrate)
    muscle_force_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    excitation:
      # Amplitude of the co-contraction excitation, a fraction of the pretension that the
      # allocation's target tensions swing by (each muscle at its own period; the torque is
      # unchanged); 0: off
      co_contraction: 0.0
      # Period of the first muscle's co-contraction swing (s); the others' are longer by an
      # irrational step, so that no two swing together
      period_s: 1.3
    muscle_threshold:
      # Each muscle's threshold pressure at rest, below which it pulls nothing (Pa, muscle order of
      # the shoulder parameters; rig calibration, pma-calibrate)
      rest_pa: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      # Each muscle's rise of the threshold pressure per unit of contraction (Pa; 1e6 is 10 kPa per
      # percent)
      per_contraction_pa: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    # Tension (N) held before a reference and aimed at by the allocation; 0: the shoulder model's
    # pretension_n
    pretension_n: 0.0
    # Muscle force allocation QP solver: active_set (exact, fast) or proxsuite
    allocation_solver: active_set
    # Joint states older than this are stale (s)
    joint_state_timeout_s: 0.1
    # Best-effort QoS on joint_states and the command topics
    best_effort_qos: false
    # Shoulder parameters YAML; empty: pma_description's default
    params_file: ''
    # Period of /diagnostics (steady clock, s)
    diagnostics_period_s: 1.0
