arena:
  width_m: 1.43
  height_m: 0.8
  pixels_x: 1920
  pixels_y: 1080
attractive:
  sigma_x_m: 0.06
  sigma_y_m: 0.06
  rho: 0.0
  peak: 0.9653920193993242
  enabled: true
  cutoff_sigmas: 8.0
  half_life_s: null
  diffusion_m2_s: 0.0
  emission: instant
repellent:
  sigma_x_m: 0.075
  sigma_y_m: 0.075
  rho: 0.0
  peak: 0.910883059621661
  enabled: true
  cutoff_sigmas: 8.0
  half_life_s: null
  diffusion_m2_s: 0.0
  emission: instant
species: []
goals:
  grid: null
  spacing_m:
  - 0.22
  - 0.22
  positions: null
robots:
  count: 6
  placement:
    wall_clearance_m: 0.03
    gap_m: 0.02
    goal_clearance_m: 0.12
    max_attempts: 100000
  poses: null
trial:
  seed: 1
  t_out_s: 900.0
  control_rate_hz: 5.0
  mode: sim
  timing: lockstep
  sensing: screen
  success_tolerance_m: 0.11
  response_timeout_s: 2.0
  startup_timeout_s: 60.0
  pose_timeout_s: 1.0
  status_period_s: 1.0
  image_period_s: 1.0
  progress_period_s: 10.0
controller:
  base_speed_m_s: 0.04
  turn_gain_m_s_rad: 0.07794708930733656
  max_turn_rate_rad_s: 5.465357661678099
  guide_threshold: 8.885797832425416
  stop_threshold: 226.7503912216693
  wander_turn_max_rad: 0.5835584347215831
  wander_interval_s: 24.796899579425165
  avoid_range_m: 0.033147369527493045
  avoid_turn_min_rad: 1.342822411114617
  avoid_turn_max_rad: 2.651012516268642
  avoid_straight_s: 0.3
  release: true
  attractive_channel: blue
  repellent_channel: red
