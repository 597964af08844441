# colcos-sweep custom --spec docs/examples/emitting-repellent.yaml (docs/pheromones.md)
# The repellent evaporates fast (half-life 20 s), but a robot that released keeps emitting
# it while it stands on its goal. Steady state at the centre: peak * half_life / ln 2, so
# peak 0.045 per second gives the paper's static 1.3 of full scale.
name: emitting-repellent
base: {robots.count: 6, repellent.half_life_s: 20.0, repellent.emission: continuous}
grid:
  repellent.peak: [0.015, 0.045, 0.135]
