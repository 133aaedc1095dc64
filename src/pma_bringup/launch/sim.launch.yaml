# The simulated rig in lockstep: planner, controller, MuJoCo simulator, recorder.
# Same graph as hardware.launch.yaml; only the plant node differs (docs/interfaces.md).
#   ros2 launch pma_bringup sim.launch.yaml bag:=/tmp/run1      (real Jazzy install)
#   pma-launch sim.launch.yaml bag:=/tmp/run1                   (this workspace)
launch:
- arg:
    name: config
    default: "$(find-pkg-share pma_bringup)/config/sim.yaml"
    description: "Parameters of every node of this graph (sections per node name)"
- arg:
    name: overrides
    default: "$(find-pkg-share pma_bringup)/config/no_overrides.yaml"
    description: "A parameters file applied last to every node (per-run settings)"
- arg:
    name: record
    default: "true"
    description: "Run the recorder"
- arg:
    name: bag
    default: "rosbag2_%Y_%m_%d-%H_%M_%S"
    description: "Bag directory of the recorder (strftime patterns expand to the start time)"
- arg:
    name: lockstep_wait_subscribers
    default: "2"
    description: "joint_states subscribers the simulator waits for (controller + recorder; 1 with record:=false)"
- arg:
    name: lockstep_wait_command_subscribers
    default: "2"
    description: "pma/pressure_command subscribers the simulator waits for (its own + the recorder's, so the bag holds the commands from t = 0; 1 with record:=false)"
- arg:
    name: description
    default: "true"
    description: "Publish robot_description"

# The recorder first: it subscribes before anything is published.
- node:
    pkg: pma_bringup
    exec: recorder
    name: recorder
    output: screen
    if: "$(var record)"
    param:
    - from: "$(var config)"
    - name: output_dir
      value: "$(var bag)"
    - from: "$(var overrides)"
- node:
    pkg: pma_ros
    exec: description_publisher
    name: description_publisher
    output: screen
    if: "$(var description)"
    param:
    - from: "$(var config)"
    - from: "$(var overrides)"
- node:
    pkg: pma_planner
    exec: planner
    name: planner
    output: screen
    param:
    - from: "$(var config)"
    - from: "$(var overrides)"
- node:
    pkg: pma_control
    exec: controller
    name: controller
    output: screen
    param:
    - from: "$(var config)"
    - from: "$(var overrides)"
# The plant. Its exit (max_sim_time_s reached) ends the launch.
- node:
    pkg: pma_sim
    exec: mujoco_sim
    name: mujoco_sim
    output: screen
    on_exit: shutdown
    param:
    - from: "$(var config)"
    - name: lockstep_wait_subscribers
      value: "$(var lockstep_wait_subscribers)"
    - name: lockstep_wait_command_subscribers
      value: "$(var lockstep_wait_command_subscribers)"
    - from: "$(var overrides)"
