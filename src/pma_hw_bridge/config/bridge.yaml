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
    slew_rate_pa_s: 5.0e+6
    safe_state: vent                 # vent | hold_pretension
    pretension_pa: [100000.0]
    auto_resume: true
    rate_hz: 200.0
    best_effort_qos: false
