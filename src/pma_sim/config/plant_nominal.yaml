# The nominal plant: exactly pma_description's model (shoulder.yaml), ideal valves and sensors.
# Every key of a plant file is optional; an absent key takes the nominal value listed here
# (see pma_sim/plant_file.py). Unknown keys are an error.
#   mass_scale: 1.0             inertia_scale: 1.0          com_offset_m: [0, 0, 0]
#   pma_force_scale: 1.0        valve_time_constant_s: 0.0  valve_delay_s: 0.0
#   pressure_resolution_pa: null (12-bit D/A over [0, P_max]; 0 = no quantization)
#   valve_hysteresis_pa: 0.0    pma_damping_n_s_m: 0.0
#   joint_viscous_friction: 0.0 joint_coulomb_friction: 0.0 joint_coulomb_velocity_rad_s: 0.01
#   joint_stop_rad: 0.0 (mechanical stop of each ball joint's rotation angle; 0 = none)
#   imu_rate_hz: 500.0          imu_angle_noise_rad: 0.0    imu_rate_noise_rad_s: 0.0
#   seed: 0
{}
