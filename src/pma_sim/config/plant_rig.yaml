# The rig-like plant: mujoco_sim's default (parameter plant_file empty). pma_description's model
# (masses, muscles, geometry: what the controller knows) on a rig's valves, joints and stops, so
# that `ros2 launch pma_bringup sim.launch.yaml` with its defaults runs the controller against
# what it was designed for (its lead filter expects a valve lag of this order) and an unstable
# run stays bounded. Keys and nominal values: plant_nominal.yaml; contracts: plant_file.py.
#
# Valves (Festo VPPM proportional pressure regulators): step responses in the tens of
# milliseconds depending on the connected volume (/work/shared/reference/pma-data.md, "Valves";
# application notes quote 50-100 ms for the smaller VPPE/VPPF types): a 30 ms first-order lag for
# a muscle and its short tubing, plus a 5 ms transport delay (the drive's update, the regulator's
# own loop, the tubing). The D/A is the nominal 12-bit one.
valve_time_constant_s: 0.030
valve_delay_s: 0.005
# Ball-hinge friction: no datasheet for these hand-built hinges; 0.05 N m Coulomb and
# 0.05 N m s/rad viscous per axis, the estimate the benchmark plant (issue 5) uses.
joint_coulomb_friction: 0.05
joint_viscous_friction: 0.05
# Mechanical stops at 0.4 rad (23 deg) of each ball joint's total rotation: clear of the 12 deg
# joint box (its corners need 0.37 rad) and of the planner's references (the default GA circle
# reaches 0.28 rad on the scapula hinge, the joint sines 0.25), so they only ever catch an arm
# that has left its task. (The nominal plant has the same stops.)
joint_stop_rad: 0.4
