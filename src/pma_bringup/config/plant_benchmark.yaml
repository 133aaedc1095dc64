# The benchmark plant (issue 5): how the simulated rig differs from the controller's nominal model.
# Read by pma_sim's mujoco_sim (parameter plant_file); every key is optional, see
# pma_sim/config/plant_nominal.yaml for the nominal values and pma_sim/plant_file.py for ranges.
mass_scale: 1.15              # every link mass
inertia_scale: 1.15           # every link inertia
com_offset_m: [0.0, 0.0, 0.003]
pma_force_scale: 0.90         # every muscle's force
valve_time_constant_s: 0.030
valve_delay_s: 0.005
pressure_resolution_pa: 250
joint_viscous_friction: 0.05  # N m s / rad, every joint axis
joint_coulomb_friction: 0.05  # N m
imu_rate_hz: 200
imu_angle_noise_rad: 0.00035
imu_rate_noise_rad_s: 0.0017
seed: 1
