"""The paper's two static species (goals attractive, releases repellent) rendered and sensed
at t = 0: what many tests build their screens and readings from, in one call each."""

from __future__ import annotations

import numpy as np

from colcos_arena.pheromones import paper_layers
from colcos_arena.screen import render_layers
from colcos_arena.sensors import layer_levels
from colcos_interfaces_py.spec import RobotSpec
from colcos_interfaces_py.world import ArenaConfig, PheromoneConfig, Sensing


def render(attractive: np.ndarray, repellent: np.ndarray, repellent_active: np.ndarray,
           attractive_spec: PheromoneConfig, repellent_spec: PheromoneConfig,
           arena: ArenaConfig) -> np.ndarray:
    """The screen image ``[H, W, 3]`` uint8 of one trial (eq. 8 with the text's colours):
    goals ``attractive[G, 2]`` (blue), releases ``repellent[N, 2]`` where
    ``repellent_active`` (red)."""
    layers = paper_layers(attractive_spec, repellent_spec, attractive[None], repellent[None],
                          repellent_active[None], np.zeros((1, len(repellent))))
    return render_layers(layers, 0.0, arena)


def colour_levels(points: np.ndarray, attractive: np.ndarray, repellent: np.ndarray,
                  repellent_active: np.ndarray, attractive_spec: PheromoneConfig,
                  repellent_spec: PheromoneConfig, arena: ArenaConfig, sensing: Sensing,
                  spec: RobotSpec) -> np.ndarray:
    """``sensors.layer_levels`` ``[B, N, 4, 3]`` under ``points[B, N, 4, 2]``: goals
    ``attractive[B, G, 2]`` (blue), releases ``repellent[B, N, 2]`` where
    ``repellent_active`` (red)."""
    layers = paper_layers(attractive_spec, repellent_spec, attractive, repellent,
                          repellent_active, np.zeros(repellent.shape[:2]))
    return layer_levels(points, layers, 0.0, arena, sensing, spec)
