# colcos-sweep custom --spec docs/examples/evaporating-repellent.yaml (docs/pheromones.md)
# The paper's six-robot deployment (experiment A) with a repellent that evaporates:
# how long must "this goal is taken" last?
name: evaporating-repellent
base: {robots.count: 6}
grid:
  repellent.half_life_s: [null, 600.0, 200.0, 60.0, 20.0]
