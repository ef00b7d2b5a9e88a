# Everything except the plant: real drivers publish imu/subject, imu/base, hexapod/state,
# wheels/states and odom (see `wmds check-driver`) and execute hexapod/setpoint and wheels/command.
# Runs on wall-clock time until Ctrl-C.
schema_version: 1
description: the graph without the plant, for the real simulator's drivers
nodes:
  hexapod_controller:
    package: wmds_control
    executable: hexapod_controller
    sections: [vehicle, plant, road, hexapod_controller]
    parameters: {run.time_mode: realtime}
  motion_cueing:
    package: wmds_control
    executable: motion_cueing
    sections: [vehicle, scenario, motion_cueing]
    parameters: {run.time_mode: realtime}
  motion_control:
    package: wmds_control
    executable: motion_control
    sections: [vehicle, plant, motion_control]
    parameters: {run.time_mode: realtime}
  evaluator:
    package: wmds_eval
    executable: evaluator
    sections: [evaluation]
    parameters: {run.time_mode: realtime}
  recorder: {package: wmds_bringup, executable: recorder}
end_with: []
stop_last: [recorder]
