"""How an episode's conditions look through the dashcam: palette, lighting, haze and precipitation.

A :class:`Look` is derived once per episode from :class:`envs.truth.Conditions`. Lighting is a multiplicative
illumination (ambient light plus the ego's headlight cone); weather adds distance haze (fog, and milder haze in rain
and snow), a contrast loss toward grey (rain) and particles drawn on top (rain streaks, snow flakes); the surface
sets the road colours and whether the road mirrors lights (wet, ice).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envs.truth import Conditions

RGB = tuple[int, int, int]


@dataclass(frozen=True)
class Look:
    """Palette and light model of one episode.

    :param sky_top: sky colour at the top of the image
    :param sky_horizon: sky colour at the horizon (also the haze colour)
    :param verge: grass beside the road
    :param shoulder: shoulder asphalt
    :param surface: lane asphalt
    :param pool: asphalt under a street light (before the darkening by ``ambient``)
    :param marking: painted lines
    :param ambient: ambient illumination, 1 = daylight
    :param headlights: strength of the ego's headlight cone added to ``ambient`` (0 = off)
    :param lights_on: other road users run tail lights and headlights
    :param street_lights: street lights along road edges
    :param visibility_m: distance at which haze hides 95 % of an object [m]; ``inf`` = no haze
    :param contrast: 1 = full contrast; lower blends the image toward the haze colour (rain)
    :param rain: draw rain streaks
    :param snow: draw snow flakes
    :param reflective: wet or icy road: lights and bodies are mirrored in it
    """

    sky_top: RGB
    sky_horizon: RGB
    verge: RGB
    shoulder: RGB
    surface: RGB
    pool: RGB
    marking: RGB
    ambient: float
    headlights: float
    lights_on: bool
    street_lights: bool
    visibility_m: float
    contrast: float
    rain: bool
    snow: bool
    reflective: bool

    def haze(self, distance_m: np.ndarray | float) -> np.ndarray | float:
        """Fraction of the haze colour seen at this distance [m], 0 near → 1 far (Koschmieder, 5 % at visibility)."""
        if math.isinf(self.visibility_m):
            return np.zeros_like(distance_m) if isinstance(distance_m, np.ndarray) else 0.0
        return 1.0 - np.exp(-3.0 * np.asarray(distance_m) / self.visibility_m)

    def illumination(self, ahead_m: np.ndarray | float, right_m: np.ndarray | float) -> np.ndarray | float:
        """Light falling on a point ``ahead_m`` ahead of and ``right_m`` right of the camera (1 = daylight).

        Ambient light plus the ego's low-beam cone: about ±18° wide, fading in over the first 6 m and with the
        square of the distance beyond 30 m.
        """
        ahead = np.maximum(np.asarray(ahead_m, dtype=np.float64), 1e-3)
        if self.headlights <= 0.0:
            return np.minimum(1.0, self.ambient + 0.0 * ahead)
        angle = np.arctan2(np.asarray(right_m, dtype=np.float64), ahead)
        cone = np.exp(-((angle / 0.32) ** 2))
        fade_in = np.clip((ahead - 1.0) / 5.0, 0.0, 1.0)
        falloff = np.minimum(1.0, (30.0 / ahead) ** 2)
        return np.minimum(1.0, self.ambient + self.headlights * cone * fade_in * falloff)


_LIGHTING: dict[str, dict] = {
    "day": dict(sky_top=(95, 150, 215), sky_horizon=(190, 210, 230), ambient=1.0, headlights=0.0, lights_on=False),
    "dusk": dict(sky_top=(70, 80, 130), sky_horizon=(235, 150, 95), ambient=0.55, headlights=0.3, lights_on=True),
    "night_lit": dict(sky_top=(8, 10, 22), sky_horizon=(40, 38, 48), ambient=0.3, headlights=0.7, lights_on=True),
    "night_unlit": dict(sky_top=(2, 3, 8), sky_horizon=(10, 11, 16), ambient=0.06, headlights=0.95, lights_on=True),
}

_SURFACE: dict[str, dict] = {
    "dry": dict(surface=(88, 88, 92), shoulder=(108, 104, 98), marking=(235, 235, 230), reflective=False),
    "wet": dict(surface=(52, 54, 60), shoulder=(70, 68, 66), marking=(190, 192, 192), reflective=True),
    "snow": dict(surface=(196, 198, 204), shoulder=(228, 230, 234), marking=(236, 236, 240), reflective=False),
    "ice": dict(surface=(112, 122, 136), shoulder=(200, 206, 214), marking=(205, 210, 215), reflective=True),
}

_WEATHER: dict[str, dict] = {
    "clear": dict(visibility_m=math.inf, contrast=1.0, rain=False, snow=False, haze=None),
    "rain": dict(visibility_m=350.0, contrast=0.82, rain=True, snow=False, haze=(150, 155, 162)),
    "fog": dict(visibility_m=70.0, contrast=1.0, rain=False, snow=False, haze=(198, 200, 204)),
    "snow": dict(visibility_m=180.0, contrast=0.9, rain=False, snow=True, haze=(215, 218, 224)),
}


def _scale(rgb: RGB, k: float) -> RGB:
    return tuple(int(min(255, round(c * k))) for c in rgb)  # type: ignore[return-value]


def look_for(conditions: Conditions) -> Look:
    """The :class:`Look` of these conditions."""
    light = _LIGHTING[conditions.lighting]
    surface = _SURFACE[conditions.surface]
    weather = _WEATHER[conditions.weather]
    ambient = light["ambient"]
    sky_top, sky_horizon = light["sky_top"], light["sky_horizon"]
    if weather["haze"] is not None:  # overcast: the sky is the haze, dimmed by the light level
        sky_horizon = _scale(weather["haze"], ambient)
        sky_top = _scale(weather["haze"], 0.85 * ambient)
    verge = (215, 220, 228) if conditions.surface == "snow" or conditions.weather == "snow" else (74, 112, 52)
    pool_gain = 0.85 / ambient
    return Look(
        sky_top=sky_top,
        sky_horizon=sky_horizon,
        verge=verge,
        shoulder=surface["shoulder"],
        surface=surface["surface"],
        pool=_scale((205, 190, 150), pool_gain * 0.55),
        marking=surface["marking"],
        ambient=ambient,
        headlights=light["headlights"],
        lights_on=light["lights_on"],
        street_lights=conditions.lighting == "night_lit",
        visibility_m=weather["visibility_m"],
        contrast=weather["contrast"],
        rain=weather["rain"],
        snow=weather["snow"],
        reflective=surface["reflective"],
    )
