# Defaults of the `bridge` node (pma_hw_bridge).
# Generated from pma_hw_bridge/bridge_parameters.yaml by
# `python3 -m pma_description.param_schema --write`: edit the schema, not this file.
# A parameters file: copy it to override any of them (--params-file).
bridge:
  ros__parameters:
    # Valve output: dry_run (no device), iio (Linux IIO DAC/ADC in sysfs), modbus (Modbus TCP
    # analog I/O module)
    backend: dry_run
    # Valve calibration YAML (channels, V per Pa, offsets, ranges, Modbus registers); empty:
    # config/valves_vppm.yaml
    calibration_file: ''
    # Shoulder parameters YAML (p_max per muscle); empty: pma_description's shoulder.yaml
    params_file: ''
    # IIO device directory of the D/A outputs
    iio_device_path: /sys/bus/iio/devices/iio:device0
    # IIO device directory of the A/D inputs (valve actual values); empty: iio_device_path
    iio_feedback_device_path: ''
    # Modbus TCP I/O module address
    modbus_host: 127.0.0.1
    # Modbus TCP port
    modbus_port: 502
    # Modbus unit (device) id
    modbus_unit: 1
    # Modbus request timeout (s)
    modbus_timeout_s: 0.05
    # Gyroscopes: serial (WitMotion protocol on two serial ports), topics (sensor_msgs/Imu from any
    # driver), none (no attitude, no IMU watchdog)
    imu_source: serial
    # Serial device of the scapula sensor
    scapula_serial_port: /dev/ttyUSB0
    # Baud rate of the scapula sensor
    scapula_serial_baud: 115200
    # Serial device of the humerus sensor
    humerus_serial_port: /dev/ttyUSB1
    # Baud rate of the humerus sensor
    humerus_serial_baud: 115200
    # sensor_msgs/Imu topic of the scapula sensor (imu_source topics; best-effort subscription,
    # matches any publisher)
    scapula_imu_topic: sensors/scapula/imu
    # sensor_msgs/Imu topic of the humerus sensor
    humerus_imu_topic: sensors/humerus/imu
    # Scapula sensor frame in the scapula frame, X-Y-Z Euler angles (rad, R = Rx Ry Rz)
    scapula_mounting_euler_xyz: [0.0, 0.0, 0.0]
    # Humerus sensor frame in the humerus frame, X-Y-Z Euler angles (rad)
    humerus_mounting_euler_xyz: [0.0, 0.0, 0.0]
    # Safe state when no valid pressure command arrives for this long (s)
    command_timeout_s: 0.1
    # Safe state when a gyroscope gives no valid sample for this long (s); 0: no gyroscope watchdog
    imu_timeout_s: 0.1
    # Largest pressure change per second of any valve (Pa/s)
    slew_rate_pa_s: 100000000.0
    # What the valves get on a fault or exit: vent (0 Pa) or hold_pretension (pretension_pa); an
    # emergency stop always vents
    safe_state: vent
    # Pretension pressure (Pa): one value, or one per muscle; never above the muscle's p_max
    pretension_pa: [100000.0]
    # After a watchdog fault clears, resume on a new command (ramping at the slew rate); false:
    # only ~/reset leaves the safe state
    auto_resume: true
    # Main loop rate: serial polling, slew limit, feedback, publishing (Hz)
    rate_hz: 200.0
    # Best-effort instead of reliable QoS on the state topics
    best_effort_qos: false
    # Lifecycle: configure and activate at start-up, as a plain node starts; false: wait in
    # UNCONFIGURED, valves untouched, for `ros2 lifecycle set /bridge configure`, then `activate`
    autostart: true
