# The nominal plant: exactly pma_description's model (shoulder.yaml), ideal valves and sensors,
# and the ball joints' stops (a real shoulder cannot turn 180 deg).
# Every key of a plant file is optional; an absent key takes the nominal value listed here
# (contracts and parsing: pma_sim/plant_file.py SCHEMA). Unknown keys are an error.
# Orders: muscles pma_1 .. pma_10; joint axes scapula x, y, z, humerus x, y, z (ball-joint body
# axes); IMUs scapula, humerus. A list key given one number (or, for imu_bias_rad_s, one
# triple) applies it to every element. mujoco_sim runs plant_rig.yaml unless told otherwise.
#   mass_scale: 1.0   [number in (0, 10]]
#       every link mass (factor)
#   inertia_scale: 1.0   [number in (0, 10]]
#       every link inertia about its COM (factor)
#   com_offset_m: zeros   [list of 3, each in [-0.1, 0.1]]
#       added to every link's centre of mass (m, link frame)
#   pma_force_model: tondu_lopez   [tondu_lopez | measured]
#       force law: the controller's, or the measured DMSP-10 map (pma_sim/data/dmsp10_force.yaml)
#   pma_force_scale: 1.0   [number or list of 10, each in (0, 2]]
#       each muscle's force (factor; one for all or one per muscle)
#   pma_force_hysteresis: 0.0   [number in [0, 0.5)]
#       fraction of force lost while shortening against lengthening (smoothed over 1 mm/s)
#   pma_length_offset_m: zeros   [list of 10, each in [-0.02, 0.02]]
#       as-built rest length minus the model's nominal length, per muscle (m)
#   attachment_offset_m: zeros   [list of 10x2x3, each in [-0.02, 0.02]]
#       origin and insertion site offsets per muscle (m, in the frames of the bodies they are on)
#   attachment_offset_std_m: 0.0   [number in [0, 0.01]]
#       or: offsets drawn from N(0, std) per coordinate with `seed` (m)
#   pma_damping_n_s_m: 0.0   [number in [0, 10000]]
#       muscle force per unit length rate (N s/m)
#   valve_time_constant_s: 0.0   [number in [0, 1]]
#       first-order pressure lag, filling and venting (s); 0 = none
#   valve_fill_time_constant_s: null   [number in [0, 1]]
#       lag while filling (s); null = valve_time_constant_s
#   valve_exhaust_time_constant_s: null   [number in [0, 1]]
#       lag while venting (s); null = valve_time_constant_s
#   valve_flow_limit_pa_s: 0.0   [number in [0, 1000000000]]
#       largest |dP/dt| the flow allows (Pa/s); 0 = none
#   valve_delay_s: 0.0   [number or list of 10, each in [0, 0.5]]
#       transport delay, rounded to physics steps (s; one or per muscle)
#   pressure_resolution_pa: null   [number in [0, 100000]]
#       D/A step (Pa); null = 12-bit over [0, P_max], 0 = none
#   valve_hysteresis_pa: 0.0   [number in [0, 200000]]
#       play width of the valve on its setpoint (Pa)
#   pressure_sensor_noise_pa: 0.0   [number in [0, 100000]]
#       std of the sensor's white noise per physics step (Pa)
#   pressure_sensor_time_constant_s: 0.0   [number in [0, 1]]
#       first-order lag of the sensor (s); 0 = none
#   pressure_sensor_offset_pa: 0.0   [number or list of 10, each in [-100000, 100000]]
#       added to the reading (Pa; one or per muscle)
#   joint_viscous_friction: 0.0   [number or list of 6, each in [0, 10]]
#       N m s/rad (one or per axis)
#   joint_coulomb_friction: 0.0   [number or list of 6, each in [0, 10]]
#       N m, tanh-smoothed (one or per axis)
#   joint_coulomb_velocity_rad_s: 0.01   [number in [0.0001, 1]]
#       tanh smoothing velocity of the Coulomb and Stribeck terms (rad/s)
#   joint_stribeck_friction: 0.0   [number or list of 6, each in [0, 10]]
#       extra breakaway friction at low speed (N m; one or per axis)
#   joint_stribeck_velocity_rad_s: 0.1   [number in [0.0001, 10]]
#       Stribeck velocity: the breakaway part decays as exp(-(w / this)^2) (rad/s)
#   joint_stop_rad: 0.4   [number in [0, 3]]
#       mechanical stop of each ball joint's rotation angle (rad); 0 = none
#   imu_rate_hz: 500.0   [number in (0, 10000]]
#       sample rate (Hz)
#   imu_angle_noise_rad: 0.0   [number in [0, 0.1]]
#       std of the attitude error, per axis (rad)
#   imu_rate_noise_rad_s: 0.0   [number in [0, 1]]
#       std of the gyro error, per axis (rad/s)
#   imu_bias_rad_s: zeros   [list of 3 or list of 2x3, each in [-1, 1]]
#       gyro bias added to the rates in the IMU's frame (rad/s; one xyz for both, or one per IMU)
#   imu_mounting_error_rad: zeros   [list of 2x3, each in [-0.5, 0.5]]
#       rotation vector of each IMU's frame against its segment (rad)
#   imu_latency_s: 0.0   [number in [0, 0.5]]
#       a sample is reported this long after it was measured (s, rounded to physics steps)
#   seed: 0   [integer in [0, 4294967296)]
#       random streams: IMU noise, pressure noise, drawn attachments (each its own)
{}
