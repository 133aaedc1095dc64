# Defaults of the hardware bridge node (`ros2 run pma_hw_bridge bridge`). Descriptions and
# ranges: pma_hw_bridge/bridge_node.py (PARAMS). SI units; angles in rad.
bridge:
  ros__parameters:
    backend: dry_run                 # dry_run | iio | modbus
    calibration_file: ""             # "": share/pma_hw_bridge/config/valves_vppm.yaml
    params_file: ""                  # "": pma_description's shoulder.yaml (p_max per muscle)
    iio_device_path: /sys/bus/iio/devices/iio:device0
    iio_feedback_device_path: ""     # "": the same device as the outputs
    modbus_host: 127.0.0.1
    modbus_port: 502
    modbus_unit: 1
    modbus_timeout_s: 0.05
    imu_source: serial               # serial | topics | none
    scapula_serial_port: /dev/ttyUSB0
    scapula_serial_baud: 115200
    humerus_serial_port: /dev/ttyUSB1
    humerus_serial_baud: 115200
    scapula_imu_topic: sensors/scapula/imu
    humerus_imu_topic: sensors/humerus/imu
    scapula_mounting_euler_xyz: [0.0, 0.0, 0.0]
    humerus_mounting_euler_xyz: [0.0, 0.0, 0.0]
    command_timeout_s: 0.1
    imu_timeout_s: 0.1
    # 0.8 MPa in 8 ms (at most 0.5 MPa per 5 ms write): far faster than the valves' own step (a
    # 30 ms lag), so the limit bounds a jump without adding a lag the controller does not know.
    # 5e6 (0.8 MPa in 160 ms) rate-limited the controller's lead-compensated commands whenever
    # the arm moved fast (the vented arm falling at start-up) into a limit cycle between the
    # stops (pma_bringup test_hardware_launch.py: 28-300 recoveries in 2 runs of 3; 0-5 now).
    slew_rate_pa_s: 1.0e+8
    safe_state: vent                 # vent | hold_pretension
    pretension_pa: [100000.0]
    auto_resume: true
    rate_hz: 200.0
    best_effort_qos: false
    autostart: true                  # configure + activate at start; false: ros2 lifecycle set
