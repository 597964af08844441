"""The arena side: pheromone field, screen rendering, physics, sensing, referee, node."""
