# colcos-calibrate spec: the paper's fixed values held (v_b 4 cm/s, sigma_A 6 cm,
# sigma_R = sigma_A + 1.5 cm, the 1.43 x 0.80 m arena, the paper's goal grids at 22 cm,
# T_out 900 s, the referee), every open parameter of the robot and the field free, scored
# on the paper's three experiments against all six trends (docs/calibration.md,
# "The calibration search", describes every key).
#   colcos-calibrate config/calibrate-time-scale.yaml --out runs/calibrate-time-scale
name: time-scale
base: {}                        # world keys held for every candidate (here: the defaults)
experiments: paper              # ablation, swarm-size and diffusion: 12 points, 10 worlds
params:                         # world key: range (float/int: low, high, log, step; categorical: choices)
  controller.turn_gain_m_s_rad: {type: float, low: 0.02, high: 0.2, log: true}
  controller.max_turn_rate_rad_s: {type: float, low: 1.0, high: 8.0}
  controller.guide_threshold: {type: float, low: 5.0, high: 120.0}
  controller.stop_threshold: {type: float, low: 200.0, high: 246.0}
  controller.wander_turn_max_rad: {type: float, low: 0.1, high: 3.1}
  controller.wander_interval_s: {type: float, low: 0.5, high: 60.0, log: true}
  controller.avoid_range_m: {type: float, low: 0.01, high: 0.045}
  controller.avoid_turn_min_rad: {type: float, low: 0.5, high: 1.6}
  controller.avoid_turn_max_rad: {type: float, low: 1.6, high: 3.14}
  controller.avoid_straight_s: {type: categorical, choices: [0.2, 0.3, 0.5, 0.7]}  # 1-4 steps at 5 Hz
  attractive.peak: {type: float, low: 0.6, high: 2.0}
  repellent.peak: {type: float, low: 0.8, high: 3.0}
enqueue:                        # candidate 0: the defaults, the study's baseline
  - controller.turn_gain_m_s_rad: 0.06
    controller.max_turn_rate_rad_s: 3.0
    controller.guide_threshold: 40.0
    controller.stop_threshold: 235.0
    controller.wander_turn_max_rad: 1.0471975511965976  # pi / 3
    controller.wander_interval_s: 8.0
    controller.avoid_range_m: 0.03
    controller.avoid_turn_min_rad: 1.5707963267948966  # pi / 2
    controller.avoid_turn_max_rad: 2.356
    controller.avoid_straight_s: 0.3
    attractive.peak: 1.0
    repellent.peak: 1.3
candidates: 20
trials_per_point: 8
seed: 4242                      # sampler seed; the trials' base seed too (trial_seed)
sampler: {kind: tpe, startup_candidates: 8}
constraints:                    # the paper's trends; each must hold for a feasible candidate
  single_pheromone_max: 0.2     # Fig. 9: attractive only, S_r <= 0.2
  both_pheromones_min: 0.9      # Fig. 9: both pheromones, S_r >= 0.9
  n_drop_min: 0.2               # Fig. 10a: S_r falls beyond N = 10 by 0.2 more than any step before
  sigma_drop_min: 0.15          # Fig. 10c: S_r falls beyond 7 cm by 0.15 more than any step before
  t_f_rise_n_min: 0.0           # Fig. 10b: mean T_f rises with N
  t_f_rise_sigma_max: 0.0       # Fig. 10d: mean T_f falls with sigma_A
objectives:
  - {kind: median_t_f, experiment: swarm-size, params: {robots: 6}}
finalists: {count: 2, trials_per_point: 100, trial_seed: 4243}
