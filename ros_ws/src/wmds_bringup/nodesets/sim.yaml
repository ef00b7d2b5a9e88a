# The full closed loop against the simulated plant (lockstep simulated time by default).
schema_version: 1
description: motion cueing, motion control, plant, hexapod controller, evaluator and recorder
nodes:
  plant: {package: wmds_sim, executable: plant, sections: [vehicle, plant, road]}
  hexapod_controller:
    package: wmds_control
    executable: hexapod_controller
    sections: [vehicle, plant, road, hexapod_controller]
  motion_cueing: {package: wmds_control, executable: motion_cueing, sections: [vehicle, scenario, motion_cueing]}
  motion_control: {package: wmds_control, executable: motion_control, sections: [vehicle, plant, motion_control]}
  evaluator: {package: wmds_eval, executable: evaluator, sections: [evaluation]}
  recorder: {package: wmds_bringup, executable: recorder}
end_with: [plant]
start_last: [plant]
stop_last: [recorder]
