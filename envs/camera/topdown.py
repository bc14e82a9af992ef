"""Top-down view of an episode: highway-env's own road renderer (pygame, offscreen) with the ground truth's boxes.

The lanes are drawn by ``highway_env.road.graphics.RoadGraphics`` exactly as highway-env shows them; the road users
come from the :class:`~envs.truth.StepTruth` (so the view needs no env, just the road, and shows brake lights,
indicators and the collision). ``SDL_VIDEODRIVER`` must be ``offscreen`` (or unset), never ``dummy``: highway-env
then disables drawing and frames come out black.
"""

from __future__ import annotations

import math
import os

import numpy as np
from highway_env.road.road import Road

from envs.camera.dashcam import blink_on
from envs.errors import InputError
from envs.truth import StepTruth, VehicleState

EGO_RGB = (50, 200, 0)
CRASH_RGB = (230, 30, 30)
LEAD_RGB = (255, 220, 0)
BRAKE_RGB = (255, 40, 30)
INDICATOR_RGB = (255, 168, 16)


class TopDown:
    """Bird's-eye view centred on the ego, ``scaling`` px per metre, travel to the right.

    :param road: the highway-env road (static lanes)
    :param width: image width [px]
    :param height: image height [px]
    :param scaling: zoom [px/m] (highway-env's default is 5.5)
    :param centering: where the ego sits in the image, fractions of (width, height)
    """

    def __init__(
        self,
        road: Road,
        width: int = 600,
        height: int = 150,
        scaling: float = 5.5,
        centering: tuple[float, float] = (0.3, 0.5),
    ) -> None:
        if os.environ.get("SDL_VIDEODRIVER") == "dummy":
            raise InputError("dummy makes highway-env render black frames; use offscreen", field="SDL_VIDEODRIVER")
        os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")
        import pygame
        from highway_env.road.graphics import RoadGraphics, WorldSurface

        self._pygame = pygame
        self.road = road
        self.width, self.height = int(width), int(height)
        self.surface = WorldSurface((self.width, self.height), 0, pygame.Surface((self.width, self.height)))
        self.surface.scaling = float(scaling)
        self.surface.centering_position = list(centering)
        self._road_graphics = RoadGraphics

    def render(self, truth: StepTruth) -> np.ndarray:
        """The view at this step: uint8 ``(height, width, 3)`` RGB."""
        pg = self._pygame
        surface = self.surface
        surface.move_display_window_to(np.array((truth.ego.x_m, truth.ego.y_m)))
        self._road_graphics.display(self.road, surface)
        flash = blink_on(truth.time_s)
        for actor in truth.actors:
            hit = truth.collision is not None and truth.collision.actor_id == actor.actor_id
            colour = CRASH_RGB if hit else actor.color_rgb
            self._box(actor, colour, flash, outline=LEAD_RGB if actor.actor_id == truth.lead_id else None)
        self._box(truth.ego, CRASH_RGB if truth.collided else EGO_RGB, flash, outline=None)
        return np.ascontiguousarray(pg.surfarray.array3d(surface).transpose(1, 0, 2))

    def _corners(self, state: VehicleState, x0: float, x1: float, y0: float, y1: float) -> list[tuple[int, int]]:
        """Pixel corners of the rectangle [x0, x1] × [y0, y1] in the vehicle frame [m]."""
        c, s = math.cos(state.heading_rad), math.sin(state.heading_rad)
        return [
            self.surface.pos2pix(state.x_m + lx * c - ly * s, state.y_m + lx * s + ly * c)
            for lx, ly in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
        ]

    def _box(self, state: VehicleState, colour: tuple[int, int, int], flash: bool, outline: tuple | None) -> None:
        pg = self._pygame
        hl, hw = state.length_m / 2, state.width_m / 2
        body = self._corners(state, -hl, hl, -hw, hw)
        pg.draw.polygon(self.surface, colour, body)
        pg.draw.polygon(self.surface, outline or (20, 20, 20), body, 2 if outline else 1)
        if state.brake_light:
            pg.draw.polygon(self.surface, BRAKE_RGB, self._corners(state, -hl, -hl + 0.5, -hw, hw))
        if flash and state.indicator != "off":
            for side in ("left", "right"):
                if state.indicator in (side, "hazard"):
                    y0, y1 = (-hw, -hw + 0.5) if side == "left" else (hw - 0.5, hw)
                    for x0, x1 in ((-hl, -hl + 0.6), (hl - 0.6, hl)):
                        pg.draw.polygon(self.surface, INDICATOR_RGB, self._corners(state, x0, x1, y0, y1))
