# The paper's main deployment (experiment A): six robots, both pheromones, goals on a 3 x 2
# grid. Every key is optional: these are the defaults (docs/parameters.md gives sources).
arena: {width_m: 1.43, height_m: 0.80, pixels_x: 1920, pixels_y: 1080}
attractive: {sigma_x_m: 0.06, sigma_y_m: 0.06, rho: 0.0, peak: 1.0}
repellent: {sigma_x_m: 0.075, sigma_y_m: 0.075, rho: 0.0, peak: 1.3, enabled: true}
goals: {grid: null, spacing_m: [0.22, 0.22]}  # null: the paper's grid for the robot count
robots:
  count: 6
  placement: {wall_clearance_m: 0.03, gap_m: 0.02, goal_clearance_m: 0.12}
trial:
  seed: 1
  t_out_s: 900.0
  control_rate_hz: 5.0
  timing: lockstep
  sensing: screen
  success_tolerance_m: 0.11
controller:
  base_speed_m_s: 0.04
  guide_threshold: 40.0
  stop_threshold: 235.0
