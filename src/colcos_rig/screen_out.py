"""Screen output: the pheromone image (and on demand the calibration markers) in a pygame
window, pixel for pixel. Plain Python (pygame/SDL), no rclpy.

The window's surface has the arena's pixel size; with ``fullscreen`` SDL scales it to the
monitor (``pygame.SCALED``), so what the surface holds is what the arena rendered.
"""

from __future__ import annotations

import os

import numpy as np

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
import pygame

from colcos_interfaces_py.world import ArenaConfig
from colcos_rig.markers import draw_calibration_markers
from colcos_rig.rig_config import CalibrationLayout


def compose(image: np.ndarray | None, arena: ArenaConfig, markers: bool,
            layout: CalibrationLayout, dictionary: str) -> np.ndarray:
    """What the screen shows: the image (black before the first one), markers on top."""
    if image is None:
        image = np.zeros((arena.pixels_y, arena.pixels_x, 3), dtype=np.uint8)
    if image.shape != (arena.pixels_y, arena.pixels_x, 3) or image.dtype != np.uint8:
        raise ValueError(f"pheromone image {image.shape} {image.dtype}: expected "
                         f"({arena.pixels_y}, {arena.pixels_x}, 3) uint8")
    return draw_calibration_markers(image, layout, dictionary, arena) if markers else image


def surface_pixels(surface: pygame.Surface) -> np.ndarray:
    """``[H, W, 3]`` uint8 copy of a surface's RGB pixels."""
    return np.ascontiguousarray(pygame.surfarray.array3d(surface).swapaxes(0, 1))


class Screen:
    """A pygame window of the arena's pixel size showing (H, W, 3) RGB images."""

    def __init__(self, arena: ArenaConfig, *, fullscreen: bool, title: str = "colcos") -> None:
        pygame.display.init()
        flags = pygame.FULLSCREEN | pygame.SCALED if fullscreen else 0
        self.size = (arena.pixels_x, arena.pixels_y)
        self.surface = pygame.display.set_mode(self.size, flags)
        pygame.display.set_caption(title)
        pygame.mouse.set_visible(not fullscreen)

    def show(self, pixels: np.ndarray) -> None:
        """Put ``pixels`` on the screen unchanged."""
        if (pixels.shape[1], pixels.shape[0]) != self.size:
            raise ValueError(f"image {pixels.shape[1]}x{pixels.shape[0]} px, screen "
                             f"{self.size[0]}x{self.size[1]}")
        frame = pygame.image.frombuffer(np.ascontiguousarray(pixels).tobytes(), self.size, "RGB")
        self.surface.blit(frame, (0, 0))
        pygame.display.flip()

    def pixels(self) -> np.ndarray:
        """What the window's surface holds now."""
        return surface_pixels(self.surface)

    def save(self, path: str) -> None:
        pygame.image.save(self.surface, path)

    def pump(self) -> bool:
        """Handle window events; False once the user closed the window or pressed Escape."""
        for event in pygame.event.get():
            if event.type == pygame.QUIT or (event.type == pygame.KEYDOWN
                                             and event.key == pygame.K_ESCAPE):
                return False
        return True

    def close(self) -> None:
        pygame.display.quit()
