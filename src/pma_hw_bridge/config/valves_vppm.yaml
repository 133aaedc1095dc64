# Valve calibration of the rig: one Festo VPPM proportional pressure regulator per muscle.
# VPPM (0-10 bar variant): setpoint 0-10 V for 0-1 MPa, actual-value output 0-10 V for 0-1 MPa,
# so volts_per_pa = 10 V / 1e6 Pa = 1e-5. The muscles' own limit (p_max_pa in
# pma_description/config/shoulder.yaml, at most 0.8 MPa for the DMSP-10) is enforced before
# these numbers are used: the highest setpoint ever written is offset_v + volts_per_pa * p_max.
# Calibrate on the rig: command a few setpoints, read a reference gauge, fit volts_per_pa and
# offset_v per valve (README: 'How to wire a real rig').
#
# Per muscle: channel (D/A output, IIO out_voltage<channel>), feedback_channel (A/D input,
# IIO in_voltage<n>; omit or null for a valve without feedback), register / feedback_register
# (Modbus holding register of the setpoint / input register of the actual value), and the
# constants below (any of them may be overridden per muscle).
schema_version: 1
defaults:
  volts_per_pa: 1.0e-5          # setpoint V per Pa
  offset_v: 0.0                 # setpoint V at 0 Pa (vent)
  voltage_range_v: [0.0, 10.0]  # what the D/A channel and the valve input accept
  feedback_volts_per_pa: 1.0e-5 # actual-value output V per Pa
  feedback_offset_v: 0.0
iio:
  output_gain: 1.0   # valve volts per D/A volt (e.g. 4.0 for a 0-2.5 V DAC behind a x4 amplifier)
  input_gain: 1.0    # A/D volts per valve volt (e.g. 0.25 for a 10 V -> 2.5 V divider)
modbus:
  output_counts_per_volt: 1000.0  # register counts per setpoint volt (here: millivolts)
  input_counts_per_volt: 1000.0   # register counts per feedback volt
  signed: false                   # true: registers hold two's-complement int16
muscles:
  pma_1: {channel: 0, feedback_channel: 0, register: 0, feedback_register: 0}
  pma_2: {channel: 1, feedback_channel: 1, register: 1, feedback_register: 1}
  pma_3: {channel: 2, feedback_channel: 2, register: 2, feedback_register: 2}
  pma_4: {channel: 3, feedback_channel: 3, register: 3, feedback_register: 3}
  pma_5: {channel: 4, feedback_channel: 4, register: 4, feedback_register: 4}
  pma_6: {channel: 5, feedback_channel: 5, register: 5, feedback_register: 5}
  pma_7: {channel: 6, feedback_channel: 6, register: 6, feedback_register: 6}
  pma_8: {channel: 7, feedback_channel: 7, register: 7, feedback_register: 7}
  pma_9: {channel: 8, feedback_channel: 8, register: 8, feedback_register: 8}
  pma_10: {channel: 9, feedback_channel: 9, register: 9, feedback_register: 9}
