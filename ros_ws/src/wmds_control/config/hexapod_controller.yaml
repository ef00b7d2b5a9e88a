# Section `hexapod_controller` of a system configuration (wmds_control.core.hexapod_controller.
# HexapodControllerConfig); all keys optional, defaults shown. Limits come from the plant's
# hexapod configuration, not from here.
hexapod_controller:
  mode_heave: clc            # off | clc | olc | preview
  mode_roll: clc
  mode_pitch: clc
  rate_hz: 1000.0
  parameter_file: ''         # '' = the shipped design for plant.vertical.{model,tyre}:
                             # hexapod_controller_params.yaml (tyre_sprung, solid) or
                             # hexapod_controller_params_<model>_<tyre>.yaml
  discretisation: bilinear   # bilinear (prewarped at the compensator pole) | zoh
  anti_windup: true          # conditioned (bilinear) / observer-based (zoh) anti-windup
  anti_windup_hz: 50.0       # observer pole (zoh only)
  governor: true             # acceleration-demand governor (docs/control.md §2.1)
  governor_margin: 0.8       # share of the hexapod acceleration limit the demand may use
  governor_attack_s: 0.005
  governor_release_s: 0.5
  washout_k: 0.1             # eq. 7.36
  perception_threshold_heave_mps2: 0.2
  perception_threshold_rotation_radps2: 0.10471975511965977   # 6 deg/s^2
  rate_derivative_cutoff_hz: 100.0
  stale_timeout_s: 0.05
  recovery_time_s: 0.5
  preview_highpass_hz: 0.2
  preview_noise_std_m: 0.0
  preview_seed: 0
  gravity_mps2: 9.81
