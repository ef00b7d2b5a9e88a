# The wmds interface contract: every topic of the node graph, written down once.
#
# Read by the nodes (QoS, rates), by `wmds check-driver` (what real drivers must provide), by the
# recorder (what to record) and rendered for people in docs/interface-contract.md.
# Topic names are relative: the launcher puts the graph in a namespace (default: none).
# Frames: x forward, y left, z up (ISO 8855 / REP 103); SI units.
schema_version: 1

frames:
  odom: floor-fixed frame the platform drives in; z up, origin at the start pose
  base_link: platform frame at the platform CG projected onto the floor; moves and yaws with the platform
  hexapod_base_link: hexapod bottom plate (HBP); rigid with the platform body, not leveled
  hexapod_top_link: hexapod top plate (HTP) at neutral pose; the pose set-point is expressed relative to it
  subject_link: the subject's measurement point (head/seat) on the HTP; leveled axes for the IMU outputs

qos:
  # Sensor streams feed the controllers sample by sample in lockstep: nothing may be dropped, so
  # they are reliable, and transient-local so that a reader matched a moment after the first
  # samples still gets them. Real drivers must offer the same. The depth is the writer's
  # history, i.e. how long a sample a starved reader (the recorder on a saturated machine) has
  # not acknowledged can still be resent: 1000 samples, 1 s at 1 kHz (docs/node-graph.md,
  # Start and transport).
  sensor: {reliability: reliable, durability: transient_local, history: keep_last, depth: 1000}
  # Commands: reliable and transient-local for the same reasons (the consumers' lockstep rule
  # drops any sample older than the one a step needs); hexapod/setpoint runs at 1 kHz, so the
  # same depth. With 50, a recorder stall of ~0.17 s at 0.35x real time lost 10 set-points.
  command: {reliability: reliable, durability: transient_local, history: keep_last, depth: 1000}
  # Published once per run and kept for late joiners (recorder, check-driver).
  latched: {reliability: reliable, durability: transient_local, history: keep_last, depth: 1}
  # Status: a lost message is replaced by the next one.
  status: {reliability: reliable, durability: volatile, history: keep_last, depth: 10}
  clock: {reliability: reliable, durability: transient_local, history: keep_last, depth: 200}

# plausible: value ranges per message field path (every numeric leaf below it); values outside,
# NaN or Inf make `wmds check-driver` fail and make the receiving nodes reject the sample.
topics:
  /clock:
    type: rosgraph_msgs/msg/Clock
    publisher: plant
    qos: clock
    rate_hz: 100
    description: simulated time for timers (data flow uses message stamps); owned by the plant, absent on hardware
    driver: false
  imu/subject:
    type: sensor_msgs/msg/Imu
    publisher: plant
    qos: sensor
    rate_hz: 1000
    frame_id: subject_link
    description: specific force (gravity included, as an IMU measures it) and angular rate of the subject, leveled axes
    plausible: {linear_acceleration: [-60.0, 60.0], angular_velocity: [-10.0, 10.0]}
    driver: true
  imu/base:
    type: sensor_msgs/msg/Imu
    publisher: plant
    qos: sensor
    rate_hz: 1000
    frame_id: hexapod_base_link
    description: specific force and angular rate of the hexapod bottom plate, leveled axes
    plausible: {linear_acceleration: [-60.0, 60.0], angular_velocity: [-10.0, 10.0]}
    driver: true
  hexapod/state:
    type: wmds_msgs/msg/HexapodState
    publisher: plant
    qos: sensor
    rate_hz: 1000
    frame_id: hexapod_base_link
    description: actual hexapod pose, velocity, pod lengths and saturation flags
    plausible: {pose.position: [-0.5, 0.5], velocity.linear: [-2.0, 2.0], velocity.angular: [-5.0, 5.0]}
    driver: true
  wheels/states:
    type: wmds_msgs/msg/WheelStates
    publisher: plant
    qos: sensor
    rate_hz: 100
    frame_id: odom
    description: wheel loads, contact points, floor height and slope, strokes, tyre deflections
    plausible: {vertical_load_n: [0.0, 30000.0], road_height_m: [-0.2, 0.2]}
    driver: true
  odom:
    type: nav_msgs/msg/Odometry
    publisher: plant
    qos: sensor
    rate_hz: 100
    frame_id: odom
    child_frame_id: base_link
    description: horizontal platform state (pose in odom, twist in base_link)
    plausible: {pose.pose.position: [-1000.0, 1000.0], twist.twist.linear: [-20.0, 20.0]}
    driver: true
  run_info:
    type: wmds_msgs/msg/RunInfo
    publisher: plant
    qos: latched
    rate_hz: 0
    description: configuration, hash and seed of the run (the hardware launcher publishes it when there is no plant)
    driver: false
  hexapod/setpoint:
    type: wmds_msgs/msg/HexapodSetpoint
    publisher: hexapod_controller
    qos: command
    rate_hz: 1000
    frame_id: hexapod_base_link
    description: 6-DoF pose set-point of the HTP with commanded accelerations and per-DoF mode
    driver: false
  wheels/command:
    type: wmds_msgs/msg/WheelCommand
    publisher: motion_control
    qos: command
    rate_hz: 100
    frame_id: base_link
    description: steering angles, drive torques and demanded forces of the three wheels
    driver: false
  motion/demanded_acceleration:
    type: geometry_msgs/msg/AccelStamped
    publisher: motion_cueing
    qos: command
    rate_hz: 100
    frame_id: base_link
    description: demanded horizontal platform acceleration (linear x, y) and yaw acceleration (angular z)
    driver: false
  motion/tilt:
    type: wmds_msgs/msg/TiltCommand
    publisher: motion_cueing
    qos: command
    rate_hz: 100
    frame_id: base_link
    description: tilt-coordination roll and pitch for the hexapod
    driver: false
  motion/reference_specific_force:
    type: geometry_msgs/msg/Vector3Stamped
    publisher: motion_cueing
    qos: command
    rate_hz: 100
    frame_id: subject_link
    description: horizontal specific force the motion cueing intends the subject to feel (a_ref of the Weber ratio)
    driver: false
  evaluation/vibration:
    type: wmds_msgs/msg/VibrationMetrics
    publisher: evaluator
    qos: status
    rate_hz: 10
    frame_id: subject_link
    description: ISO 2631 weighted running r.m.s. per DoF, total vibration value, exceedance share
    driver: false
  evaluation/weber:
    type: wmds_msgs/msg/WeberRatio
    publisher: evaluator
    qos: status
    rate_hz: 10
    frame_id: subject_link
    description: Weber ratio and direction deviation of the felt horizontal specific force
    driver: false
  /diagnostics:
    type: diagnostic_msgs/msg/DiagnosticArray
    publisher: every node
    qos: status
    rate_hz: 1
    description: health of every node (rejected inputs, stale inputs, lockstep timeouts, saturation)
    driver: false
