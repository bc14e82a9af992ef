"""The dashcam: first-person frames of an episode drawn with OpenCV from the ground truth of each step.

Painter's algorithm on a flat world: a precomputed sky/verge background, the road's ground quads (shoulders, lane
surfaces, street-light pools, markings) in layer order, a per-pixel light/haze map for the ground (precomputed, since
the ground seen through a pitched, roll-free camera depends on the pixel only), then road users as shaded boxes from
far to near with their lamps, then precipitation, motion blur and sensor noise. Static geometry is prepared once per
episode; :meth:`Dashcam.render` reads only the :class:`~envs.truth.StepTruth` and never touches the simulation.
The cost is mostly Python and numpy call overhead per drawn polygon, not pixels, so: everything per-vertex is
vectorised; the rows above the horizon are lit once per episode; each body model's candidate polygons (mirror images,
shadow, faces, lamp streaks, lamps) are laid out once per episode, and per frame one batch of array operations per
body model picks, orders and colours them for all its actors; road users wholly outside the frustum are culled first.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from highway_env.road.road import Road
from pydantic import ValidationError

from envs.camera.bodies import Body, body_for, gait_phase
from envs.camera.config import CameraConfig
from envs.camera.look import Look, look_for
from envs.camera.projection import Pinhole, Pose
from envs.camera.road_mesh import STREET_LIGHT_HEIGHT_M, Layer, build_road_mesh
from envs.errors import InputError
from envs.truth import EpisodeInfo, StepTruth, VehicleState

BLINK_HZ = 1.5
"""Turn-indicator flash rate [Hz] (UN R48: 1.5 ± 0.5 Hz), 50 % duty cycle, starting lit at t = 0."""
SHIFT = 4
"""Sub-pixel bits of OpenCV's polygon fill."""
_SCALE = float(1 << SHIFT)

# Draw order of an actor's polygons: one sort key each, drawn in increasing order; actors far to near.
MIRROR_SECTION, FOOTPRINT_SECTION, FACE_SECTION, STREAK_SECTION, LAMP_SECTION = range(5)
"""Sections within an actor, drawn in this order: the mirror image of its low sides on a wet road, its ground
footprint (shadow), its box faces, its lamps' streaks on a wet road, its lamps."""
SECTION_KEYS = 64
"""Keys per section (a section holds at most this many polygons)."""
ACTOR_KEYS = 512
"""Keys per actor (room for eight sections): actor rank * ACTOR_KEYS + section * SECTION_KEYS + place."""
SIDES_PER_BOX = 5
"""Faces drawn per box (four sides and the top): a face's place is box rank (far first) * 5 + side."""

SHADOW_RGB = (18, 18, 20)
POLE_RGB = (70, 70, 76)
LIT_RGB = {
    "brake": (255, 36, 28),
    "cbrake": (255, 36, 28),
    "tail": (190, 20, 20),
    "ind": (255, 168, 16),
    "head": (255, 250, 226),
    "street": (255, 226, 160),
}
_SUN = np.array((-0.35, -0.45, 0.82)) / np.linalg.norm((-0.35, -0.45, 0.82))
"""Direction toward the sun (world frame) for Lambert shading of body faces."""
_MIRROR = np.array((1.0, 1.0, -1.0))
_RAIN_SLANT = np.array((0.18, 1.0))
"""Rain streaks run 0.18 px across per px down."""
_PLAIN, _LAMP, _DULL_LAMP = 0, 1, 2
"""Paint kinds of road users' polygons: body, lit (emissive) lamp, unlit lamp."""
UNLIT_RGB = {"brake": (118, 26, 30), "ind": (178, 124, 66), "head": (210, 210, 204)}


def blink_on(time_s: float) -> bool:
    """Whether a flashing indicator is lit at ``time_s`` [s]: lit for the first half of each 1/BLINK_HZ period."""
    return math.floor(time_s * 2.0 * BLINK_HZ + 1e-6) % 2 == 0


def camera_config(episode: EpisodeInfo) -> CameraConfig:
    """Validate the episode's ``camera`` block; bad values raise :class:`InputError` naming ``camera.<field>``."""
    try:
        return CameraConfig.model_validate(episode.camera or {})
    except ValidationError as err:
        first = err.errors()[0]
        field = ".".join(str(part) for part in ("camera", *first["loc"]))
        raise InputError(first["msg"], file=episode.suite or None, field=f"{episode.scenario_id}.{field}") from None


class _Grid:
    """Square buckets of points (quad centres) for a cheap "what is within R of here" query.

    Returned indices are sorted, so they keep the order of the points (the mesh's layer order).
    """

    def __init__(self, points: np.ndarray, margin_m: float, cell_m: float = 50.0) -> None:
        self.cell_m = cell_m
        self.margin_m = margin_m
        self.buckets: dict[tuple[int, int], np.ndarray] = {}
        if not len(points):
            return
        keys = np.floor(points / cell_m).astype(np.int64)
        order = np.lexsort((keys[:, 1], keys[:, 0]))
        keys = keys[order]
        splits = np.flatnonzero(np.any(np.diff(keys, axis=0) != 0, axis=1)) + 1
        for chunk in np.split(np.arange(len(order)), splits):
            self.buckets[(int(keys[chunk[0], 0]), int(keys[chunk[0], 1]))] = np.sort(order[chunk])

    def around(self, x_m: float, y_m: float, radius_m: float) -> np.ndarray:
        """Indices of the points in the buckets that touch the square of half-side ``radius_m + margin`` at (x, y)."""
        reach = radius_m + self.margin_m
        i0, i1 = math.floor((x_m - reach) / self.cell_m), math.floor((x_m + reach) / self.cell_m)
        j0, j1 = math.floor((y_m - reach) / self.cell_m), math.floor((y_m + reach) / self.cell_m)
        found = [
            self.buckets[(i, j)] for i in range(i0, i1 + 1) for j in range(j0, j1 + 1) if (i, j) in self.buckets
        ]
        return np.sort(np.concatenate(found)) if found else np.empty(0, dtype=np.int64)


_ROLES = ("brake", "cbrake", "ind_left", "ind_right", "head")


class _Template:
    """The candidate polygons of one body model under one look, in the vehicle frame and a fixed order, with what
    decides per actor whether each is drawn, where it goes in the draw order and its colour.

    Per actor the draw order is: the mirror image of its low sides on a wet road (they lie "under" everything else),
    its shadow, the seen faces of its boxes (far box first), its lit lamps' streaks on a wet road, its lamps.
    """

    def __init__(self, body: Body, look: Look, lamp_haze: np.ndarray) -> None:
        surface = np.array(look.surface, dtype=np.float64)
        if look.reflective:
            low = np.flatnonzero((body.face_axis < 2) & (body.boxes[body.face_part, 4] < 0.5))
        else:
            low = np.empty(0, dtype=np.int64)
        faces = len(body.faces)
        self.plain_face = np.concatenate((low, [faces], np.arange(faces)))  # face that must be seen; ``faces``: always
        self.face_axis, self.face_bound, self.face_sign = body.face_axis, body.face_bound, body.face_sign
        self.face_part = body.face_part
        self.face_k = np.arange(len(body.faces)) % SIDES_PER_BOX
        self.centres = 0.5 * (body.boxes[:, 0::2] + body.boxes[:, 1::2])
        self.base = np.concatenate((0.7 * surface + 0.3 * body.colours[body.face_part[low]],
                                    np.array(SHADOW_RGB, dtype=np.float64)[None], body.colours[body.face_part]))
        self.face_at = slice(len(low) + 1, len(low) + 1 + faces)
        lamps = body.lamps
        self.lamp_face = body.lamp_face
        self.role = np.array([_ROLES.index(lamp.role) for lamp in lamps], dtype=np.int64)
        self.always_drawn = self.role != _ROLES.index("cbrake")
        self.always_lit = (self.role == _ROLES.index("brake")) & look.lights_on
        on = {"brake": LIT_RGB["brake"], "cbrake": LIT_RGB["cbrake"], "ind_left": LIT_RGB["ind"],
              "ind_right": LIT_RGB["ind"], "head": LIT_RGB["head"]}
        off = {"brake": LIT_RGB["tail"] if look.lights_on else UNLIT_RGB["brake"], "cbrake": (0, 0, 0),
               "ind_left": UNLIT_RGB["ind"], "ind_right": UNLIT_RGB["ind"], "head": UNLIT_RGB["head"]}
        self.rgb_on = np.array([on[lamp.role] for lamp in lamps], dtype=np.float64).reshape(-1, 3)
        self.rgb_off = np.array([off[lamp.role] for lamp in lamps], dtype=np.float64).reshape(-1, 3)
        self.lights_on = look.lights_on
        self.reflective = look.reflective
        self.surface = surface
        self.lamp_haze = lamp_haze
        polys = [body.faces[low] * _MIRROR, body.footprint[None], body.faces]
        if look.reflective:  # lit lamps streak down a wet road
            quads = body.lamp_quads
            streaks = quads * _MIRROR
            z0, z1 = quads[:, 0, 2], quads[:, 2, 2]
            streaks[:, 2:, 2] = -(z1 + 2.5 * (z1 - z0) + 0.4)[:, None]
            polys.append(streaks)
        polys.append(body.lamp_quads)
        self.polys = np.concatenate(polys)
        # draw order within an actor: section * SECTION_KEYS + place; the faces' place (box rank * SIDES_PER_BOX +
        # side) comes per frame
        lamp_keys = np.arange(len(lamps))
        self.keys = np.concatenate((
            MIRROR_SECTION * SECTION_KEYS + np.arange(len(low)), [FOOTPRINT_SECTION * SECTION_KEYS],
            FACE_SECTION * SECTION_KEYS + self.face_k,
            *((STREAK_SECTION * SECTION_KEYS + lamp_keys,) if look.reflective else ()),
            LAMP_SECTION * SECTION_KEYS + lamp_keys))

    def polygons(
        self, rows: np.ndarray, eye: np.ndarray, sun: np.ndarray, shade: tuple, signals: tuple
    ) -> tuple[np.ndarray, ...]:
        """The drawn polygons of actors ``rows`` (their draw ranks) of this body: ``(sort keys, vehicle-frame
        polygons, colours, paint kinds, rows)``, one entry per polygon.

        :param eye: the camera in each actor's frame ``(n, 3)`` [m]
        :param sun: the direction toward the sun in each actor's frame ``(n, 3)``
        :param shade: ``(gain (n,), add (n, 3), haze (n,))`` at each actor
        :param signals: ``(brake light, left indicator lit, right indicator lit)``, each ``(n,)`` bool
        """
        gain, add, haze = shade
        count = len(rows)
        seen = self.face_sign * (eye[:, self.face_axis] - self.face_bound) > 0.0
        lambert = 0.55 + 0.45 * np.clip(self.face_sign * sun[:, self.face_axis], 0.0, None)
        dist = np.linalg.norm(self.centres[None] - eye[:, None], axis=2)
        rank = np.argsort(np.argsort(-dist, axis=1, kind="stable"), axis=1)  # of each box, far first
        visible = [np.concatenate((seen, np.ones((count, 1), dtype=bool)), axis=1)[:, self.plain_face]]
        mult = np.repeat(gain[:, None], len(self.plain_face), axis=1)
        mult[:, self.face_at] = lambert * gain[:, None]
        colours = [self.base[None] * mult[..., None] + add[:, None, :]]
        kinds = [np.full(mult.shape, _PLAIN)]

        brake, left, right = signals
        on = np.stack((brake, brake, left, right, np.full(count, self.lights_on)), axis=1)[:, self.role]
        emissive = on | self.always_lit
        lamp_seen = (on | self.always_drawn) & seen[:, self.lamp_face]
        lamp_rgb = np.where(on[..., None], self.rgb_on, self.rgb_off)
        veil = (0.6 * haze)[:, None, None]
        lit = (1.0 - veil) * lamp_rgb + veil * self.lamp_haze
        lamp_colour = np.where(emissive[..., None], lit, lamp_rgb * gain[:, None, None] + add[:, None, :])
        if self.reflective:
            visible.append(lamp_seen & emissive)
            colours.append(lamp_colour * 0.45 + (self.surface * gain[:, None] * 0.55)[:, None, :])
            kinds.append(np.full(on.shape, _PLAIN))
        visible.append(lamp_seen)
        colours.append(lamp_colour)
        kinds.append(np.where(emissive, _LAMP, _DULL_LAMP))
        r, t = np.nonzero(np.concatenate(visible, axis=1))
        key = self.keys[t] + ACTOR_KEYS * rows[r]
        at_face = (t >= self.face_at.start) & (t < self.face_at.stop)
        key[at_face] += SIDES_PER_BOX * rank[r[at_face], self.face_part[t[at_face] - self.face_at.start]]
        return key, self.polys[t], np.concatenate(colours, axis=1)[r, t], np.concatenate(kinds, axis=1)[r, t], rows[r]


class Dashcam:
    """First-person camera on the ego of one episode.

    :param road: the highway-env road of the episode (``env.unwrapped.road``); only its static lane geometry is read
    :param episode: episode info (conditions set the look, ``seed`` seeds noise and precipitation, ``camera`` is
        the optics)
    :param width: image width [px]; ``None`` = the camera block's ``width`` (224 by default)
    :param height: image height [px]; ``None`` = the camera block's ``height`` (224 by default)
    :param config: camera settings overriding the episode's ``camera`` block
    """

    def __init__(
        self,
        road: Road,
        episode: EpisodeInfo,
        width: int | None = None,
        height: int | None = None,
        config: CameraConfig | None = None,
    ) -> None:
        self.config = config if config is not None else camera_config(episode)
        self.width = int(width if width is not None else self.config.width)
        self.height = int(height if height is not None else self.config.height)
        if self.width < 16 or self.height < 16:
            raise InputError(f"frame size must be at least 16x16 (got {self.width}x{self.height})", field="size")
        self.episode = episode
        self.camera = Pinhole(self.config, self.width, self.height)
        self.look: Look = look_for(episode.conditions)
        self.mesh = build_road_mesh(road, street_lights=self.look.street_lights)
        palette = {
            Layer.SHOULDER: self.look.shoulder,
            Layer.SURFACE: self.look.surface,
            Layer.POOL: self.look.pool,
            Layer.MARKING: self.look.marking,
        }
        self._quad_rgb = [[float(c) for c in palette[Layer(k)]] for k in self.mesh.layers]
        self._quad_centre = self.mesh.quads.mean(axis=1)
        self._quad_radius = np.linalg.norm(self.mesh.quads - self._quad_centre[:, None, :], axis=2).max(axis=1)
        self._grid = _Grid(self._quad_centre, float(self._quad_radius.max(initial=0.0)))
        self._background = self._make_background()
        self._ground_gain, self._ground_add = self._make_ground_maps()
        self._lamp_haze = self._haze_rgb(1.0)  # what veils a lamp in haze
        self._templates: dict[int, tuple[Body, _Template]] = {}
        self._rain_span = np.array((float(self.width), float(self.height)))
        self._rain_rgb = tuple(float(v) for v in (np.array((200.0, 205.0, 215.0)) * max(self.look.ambient, 0.35)))
        # The ground only reaches the rows below the horizon (with two rows of margin for rounding): the rows above
        # it are lit here, once, and a frame lights only the rows from ``_lit_row`` down.
        self._lit_row = 0
        if self._ground_gain is not None:
            hits = self._ground_rays()[0].any(axis=1)
            self._lit_row = max(0, (int(np.argmax(hits)) if hits.any() else self.height) - 2)
            top = self._background[: self._lit_row]
            if len(top):
                cv2.multiply(top, self._ground_gain[: self._lit_row], dst=top, scale=1.0 / 255.0)
                cv2.add(top, self._ground_add[: self._lit_row], dst=top)  # type: ignore[index]  # set with the gain
            self._ground_gain = self._ground_gain[self._lit_row :]
            self._ground_add = self._ground_add[self._lit_row :]  # type: ignore[index]  # set with the gain
        self._prev: np.ndarray | None = None
        self._prev_step = -2

    # ------------------------------------------------------------------ static parts

    def _ground_rays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per pixel: does its ray hit the road, and where (ahead, right) [m], at what distance [m]."""
        cam = self.camera
        xs = (np.arange(self.width) - cam.cx) / cam.focal_px
        ys = (np.arange(self.height) - cam.cy) / cam.focal_px
        rx, ry = np.meshgrid(xs, ys)
        ahead = cam.cos_pitch - ry * cam.sin_pitch  # ray components per unit depth
        up = -cam.sin_pitch - ry * cam.cos_pitch
        hits = up < -1e-6
        t = np.where(hits, self.config.height_m / np.where(hits, -up, 1.0), np.inf)
        dist = t * np.sqrt(1.0 + rx**2 + ry**2)
        return hits, t * ahead, t * rx, dist

    def _make_background(self) -> np.ndarray:
        """Sky gradient above the horizon, verge below it."""
        look = self.look
        rows = np.arange(self.height, dtype=np.float64)[:, None]
        horizon = self.camera.horizon_row
        k = np.clip(rows / max(horizon, 1.0), 0.0, 1.0)
        sky = (1.0 - k) * np.array(look.sky_top) + k * np.array(look.sky_horizon)
        hits = self._ground_rays()[0]
        img = np.where(hits[..., None], np.array(look.verge, dtype=np.float64), sky[:, None, :])
        return np.ascontiguousarray(np.round(np.broadcast_to(img, (self.height, self.width, 3))).astype(np.uint8))

    def _make_ground_maps(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Per-pixel ``gain`` and ``add`` (uint8) so that ``ground * gain / 255 + add`` lights and hazes the ground.

        ``None`` when the look needs no change (clear day).
        """
        look = self.look
        if look.ambient >= 1.0 and math.isinf(look.visibility_m) and look.contrast >= 1.0:
            return None, None
        hits, ahead, right, dist = self._ground_rays()
        light = np.where(hits, look.illumination(np.where(hits, ahead, 1.0), np.where(hits, right, 0.0)), 1.0)
        haze = np.where(hits, look.haze(np.where(hits, dist, 0.0)), 0.0)
        haze_rgb = self._haze_rgb(light)
        gain = look.contrast * light * (1.0 - haze)
        add = (look.contrast * haze)[..., None] * haze_rgb + (1.0 - look.contrast) * np.array(look.sky_horizon)
        gain3 = np.repeat(np.round(255.0 * gain)[..., None], 3, axis=2)
        return gain3.astype(np.uint8), np.clip(np.round(add), 0, 255).astype(np.uint8)

    def _haze_rgb(self, light: np.ndarray | float) -> np.ndarray:
        """Colour of the haze: the sky at the horizon, brightened where the ego's headlights scatter in it."""
        look = self.look
        base = np.array(look.sky_horizon, dtype=np.float64)
        if look.headlights <= 0.0:
            return np.broadcast_to(base, np.shape(light) + (3,))
        scatter = np.clip(np.asarray(light) - look.ambient, 0.0, 1.0)[..., None]
        return base + scatter * 0.6 * (np.array((200.0, 200.0, 196.0)) - base).clip(0.0)

    # ------------------------------------------------------------------ per frame

    def render(self, truth: StepTruth) -> np.ndarray:
        """The frame seen from the ego at this step: uint8 ``(height, width, 3)`` RGB."""
        ego = truth.ego
        pose = self.camera.pose(ego.x_m, ego.y_m, ego.heading_rad)
        img = self._background.copy()
        self._draw_ground(img, pose)
        if self._ground_gain is not None and self._lit_row < self.height:
            lower = img[self._lit_row :]
            cv2.multiply(lower, self._ground_gain, dst=lower, scale=1.0 / 255.0)
            cv2.add(lower, self._ground_add, dst=lower)  # type: ignore[arg-type]  # set with the gain
        self._draw_objects(img, pose, truth)
        seeded = self.look.rain or self.look.snow or self.config.noise_std > 0.0
        rng = np.random.default_rng([self.episode.seed & 0xFFFFFFFF, truth.step & 0xFFFFFFFF]) if seeded else None
        if self.look.rain:
            self._draw_rain(img, rng)  # type: ignore[arg-type]  # seeded: rain draws from the generator
        if self.look.snow:
            self._draw_snow(img, rng)  # type: ignore[arg-type]  # seeded: snow draws from the generator
        img = self._sensor(img, truth.step, rng)
        return img

    def _paint(self, img: np.ndarray, polys: np.ndarray, colours: list, runs: np.ndarray | None = None) -> None:
        """Fill convex polygons ``polys`` (camera coordinates ``(N, K, 3)``, clipped at the near plane) in order with
        ``colours[i]``. Consecutive polygons with the same ``runs`` id (which must not overlap each other) go to OpenCV
        in one call."""
        pix, valid, clipped = self.camera.pixels(polys, SHIFT)
        order = np.flatnonzero(valid)
        if not len(order):
            return
        if runs is None:
            bounds = list(range(len(order) + 1))
        else:
            ids = runs[order]
            bounds = [*np.flatnonzero(np.concatenate(([True], ids[1:] != ids[:-1]))).tolist(), len(order)]
        listed = order.tolist()
        for k, end in zip(bounds[:-1], bounds[1:]):
            i = listed[k]
            if end - k == 1:
                cv2.fillConvexPoly(img, clipped.get(i, pix[i]), colours[i], cv2.LINE_8, SHIFT)
            elif clipped:
                cv2.fillPoly(img, [clipped.get(j, pix[j]) for j in listed[k:end]], colours[i], cv2.LINE_8, SHIFT)
            else:
                cv2.fillPoly(img, pix[order[k:end]], colours[i], cv2.LINE_8, SHIFT)  # type: ignore[call-overload]  # an (N, 4, 2) array is a sequence of polygons

    def _draw_ground(self, img: np.ndarray, pose: Pose) -> None:
        """Ground quads near enough and inside the frustum (tested on bounding circles first), in layer order."""
        cam = self.camera
        if not len(self.mesh.quads):
            return
        rot, offset = cam.world_to_camera(pose)
        near = self._grid.around(pose.x_m, pose.y_m, cam.far_m)
        centre = self._quad_centre[near] @ rot[:, :2].T + offset
        r = self._quad_radius[near]
        depth = centre[:, 2]
        ids = near[
            (depth + r >= cam.near_m)
            & (depth - r <= cam.far_m)
            & (np.abs(centre[:, 0]) <= cam.tan_x * (np.maximum(depth, 0.0) + r) + r)
        ]
        pts = (self.mesh.quads[ids].reshape(-1, 2) @ rot[:, :2].T + offset).reshape(-1, 4, 3)
        self._paint(img, pts, [self._quad_rgb[i] for i in ids.tolist()], self.mesh.strips[ids])

    def _shade(self, pose: Pose, x_m: np.ndarray, y_m: np.ndarray, z_m: np.ndarray) -> tuple[np.ndarray, ...]:
        """Light and haze at world points (arrays [m]): ``(gain (N,), add (N, 3), haze (N,))`` so that a surface of
        colour ``rgb`` there looks ``rgb * gain + add``."""
        look = self.look
        dx, dy = x_m - pose.x_m, y_m - pose.y_m
        c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
        ahead, right = dx * c + dy * s, dy * c - dx * s
        dist = np.sqrt(dx * dx + dy * dy + (z_m - self.config.height_m) ** 2)
        light = np.where(ahead > 0.0, look.illumination(np.maximum(ahead, 1e-3), right), look.ambient)
        haze = np.asarray(look.haze(dist))
        gain = look.contrast * light * (1.0 - haze)
        add = look.contrast * haze[:, None] * self._haze_rgb(light) + (1.0 - look.contrast) * np.array(look.sky_horizon)
        return gain, add, haze

    def _draw_objects(self, img: np.ndarray, pose: Pose, truth: StepTruth) -> None:
        """Street lights, then road users far to near. Road users out of range or wholly outside the frustum are
        culled first; the polygons of the rest are gathered in draw order, coloured and projected in one batch per
        body model, since the cost is Python and numpy call overhead per object, not pixels."""
        poles = self._poles_in_view(pose)
        actors = truth.actors
        index, x, y, height = self._actors_in_view(pose, actors)
        lights = len(poles)
        if not lights and not len(index):
            return
        # one shading batch for the street lights (at mid-height) and the road users
        mid = np.concatenate((np.full(lights, STREET_LIGHT_HEIGHT_M / 2), 0.5 * height[index]))
        gain, add, haze = self._shade(pose, np.concatenate((poles[:, 0], x[index])),
                                      np.concatenate((poles[:, 1], y[index])), mid)
        if lights:
            self._draw_street_lights(img, pose, poles, (gain[:lights], add[:lights], haze[:lights]))
        if not len(index):
            return
        gain, add, haze = gain[lights:], add[lights:], haze[lights:]
        rot, offset = self.camera.world_to_camera(pose)
        drawn = [actors[k] for k in index.tolist()]
        count = len(drawn)
        cos_h = np.array([math.cos(a.heading_rad) for a in drawn])
        sin_h = np.array([math.sin(a.heading_rad) for a in drawn])
        local_to_world = np.zeros((count, 3, 3))
        local_to_world[:, 0, 0] = cos_h
        local_to_world[:, 0, 1] = -sin_h
        local_to_world[:, 1, 0] = sin_h
        local_to_world[:, 1, 1] = cos_h
        local_to_world[:, 2, 2] = 1.0
        position = np.stack((x[index], y[index], np.zeros(count)), axis=1)
        mats = rot @ local_to_world
        shifts = position @ rot.T + offset
        ex, ey = pose.x_m - position[:, 0], pose.y_m - position[:, 1]
        eye = np.stack((cos_h * ex + sin_h * ey, cos_h * ey - sin_h * ex, np.full(count, self.config.height_m)), 1)
        sun = np.stack((cos_h * _SUN[0] + sin_h * _SUN[1], cos_h * _SUN[1] - sin_h * _SUN[0],
                        np.full(count, _SUN[2])), 1)
        brake = np.array([a.brake_light for a in drawn])
        flash = blink_on(truth.time_s)
        left = np.array([flash and a.indicator in ("left", "hazard") for a in drawn])
        right = np.array([flash and a.indicator in ("right", "hazard") for a in drawn])

        groups: dict[int, list[int]] = {}
        bodies: dict[int, Body] = {}
        for n, actor in enumerate(drawn):
            phase = gait_phase(actor.kind, actor.x_m, actor.y_m, actor.heading_rad, actor.speed_ms)
            body = body_for(actor.kind, actor.length_m, actor.width_m, actor.height_m, tuple(actor.color_rgb), phase)
            groups.setdefault(id(body), []).append(n)
            bodies[id(body)] = body
        parts = []
        for key, rows in groups.items():
            rows_ = np.array(rows)
            shade = (gain[rows_], add[rows_], haze[rows_])
            signals = (brake[rows_], left[rows_], right[rows_])
            parts.append(self._template(bodies[key]).polygons(rows_, eye[rows_], sun[rows_], shade, signals))
        keys, local, colours, kinds, owner = (np.concatenate(p) for p in zip(*parts)) if len(parts) > 1 else parts[0]
        order = np.argsort(keys)
        owner = owner[order]
        cam_polys = np.einsum("nij,nkj->nki", mats[owner], local[order]) + shifts[owner][:, None, :]
        self._paint_objects(img, cam_polys, colours[order].clip(0, 255), kinds[order])

    def _actors_in_view(self, pose: Pose, actors: tuple[VehicleState, ...]) -> tuple[np.ndarray, ...]:
        """Road users in range and not wholly outside the frustum: ``(their indices far to near, x, y, height)``, the
        last three of all ``actors``."""
        cam = self.camera
        if not actors:
            return np.empty(0, dtype=np.int64), np.empty(0), np.empty(0), np.empty(0)
        x, y, length, width, height = np.array([(a.x_m, a.y_m, a.length_m, a.width_m, a.height_m) for a in actors]).T
        dx, dy = x - pose.x_m, y - pose.y_m
        d2 = dx * dx + dy * dy
        c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
        keep = (d2 <= (cam.far_m + length) ** 2) & (dx * c + dy * s >= -length)
        rot, offset = cam.world_to_camera(pose)
        # a sphere around the body, its mirror image and lamp streaks below the road, and lamp halos
        radius = np.sqrt((0.5 * length + 0.7) ** 2 + (0.5 * width + 0.7) ** 2 + (height + 1.5) ** 2)
        centre = np.stack((x, y, np.zeros_like(x)), axis=1) @ rot.T + offset
        depth = centre[:, 2]
        keep &= depth + radius >= cam.near_m
        keep &= (np.abs(centre[:, 0]) - cam.tan_x * depth) <= radius * math.hypot(1.0, cam.tan_x)
        keep &= (np.abs(centre[:, 1]) - cam.tan_y * depth) <= radius * math.hypot(1.0, cam.tan_y)
        index = np.flatnonzero(keep)
        return index[np.lexsort((index, -d2[index]))], x, y, height  # far to near, ties in actor order

    def _template(self, body: Body) -> _Template:
        """The candidate polygons of one body model under this look (built once per body)."""
        found = self._templates.get(id(body))
        if found is None or found[0] is not body:
            found = (body, _Template(body, self.look, self._lamp_haze))
            self._templates[id(body)] = found
        return found[1]

    def _paint_objects(self, img: np.ndarray, polys: np.ndarray, colours: np.ndarray, kinds: np.ndarray) -> None:
        """Fill road users' polygons (camera coordinates, draw order). Lamps narrower than 1.5 px become a dot when
        lit (and vanish when dark), so a far brake light is never lost; lit lamps glow at night and in fog."""
        glow = self.look.ambient < 0.7 or self.look.visibility_m < 200.0
        pix, valid, clipped = self.camera.pixels(polys, SHIFT)
        centres = pix.mean(axis=1) / _SCALE
        small = ((pix.max(axis=1) - pix.min(axis=1)).max(axis=1) < 1.5 * _SCALE).tolist()
        dots = np.rint(centres).astype(np.int64).tolist()
        probe = np.clip(centres, 0, (self.width - 1, self.height - 1)).astype(np.int64).tolist()  # where a halo blends
        lamps = kinds == _LAMP
        halos = {}
        if glow and lamps.any():
            at = np.flatnonzero(lamps)
            mid = centres[at, None, :] * _SCALE
            halos = dict(zip(at.tolist(), np.rint(mid + 1.9 * (pix[at] - mid)).astype(np.int32)))
        rgb = colours.tolist()
        kinds_ = kinds.tolist()
        radius = 1 if glow else 0
        for i in np.flatnonzero(valid).tolist():
            kind = kinds_[i]
            poly = clipped.get(i)
            if poly is None:
                poly = pix[i]
                if kind != _PLAIN and small[i]:
                    if kind == _LAMP:
                        cv2.circle(img, tuple(dots[i]), radius, rgb[i], -1)
                    continue
                if kind == _LAMP and glow:
                    cx, cy = probe[i]
                    under = img[cy, cx].tolist()
                    halo_rgb = [0.5 * a + 0.5 * b for a, b in zip(rgb[i], under)]
                    cv2.fillConvexPoly(img, halos[i], halo_rgb, cv2.LINE_8, SHIFT)
            cv2.fillConvexPoly(img, poly, rgb[i], cv2.LINE_8, SHIFT)

    def _poles_in_view(self, pose: Pose) -> np.ndarray:
        """Street-light poles within range ahead ``(M, 2)`` [m], far to near."""
        poles = self.mesh.poles
        if not len(poles):
            return poles
        c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
        dx, dy = poles[:, 0] - pose.x_m, poles[:, 1] - pose.y_m
        d2 = dx * dx + dy * dy
        pick = np.flatnonzero((d2 <= self.camera.far_m**2) & (dx * c + dy * s > 0.0))
        return poles[pick[np.argsort(-d2[pick], kind="stable")]]

    def _draw_street_lights(self, img: np.ndarray, pose: Pose, poles: np.ndarray, shade: tuple) -> None:
        """Poles (far to near) with their lamps, as billboards facing the camera, in one batch; ``shade`` is
        :meth:`_shade` at their mid-height.

        They stand beyond the shoulder, so they are drawn before (behind) all road users; a pole that should hide
        part of a vehicle farther away near the road edge does not.
        """
        x, y = poles[:, 0], poles[:, 1]
        top = STREET_LIGHT_HEIGHT_M
        gain, add, haze = shade
        pole_rgb = np.array(POLE_RGB) * gain[:, None] + add
        lamp_rgb = (1.0 - 0.6 * haze[:, None]) * np.array(LIT_RGB["street"]) + 0.6 * haze[:, None] * self._lamp_haze
        polys = self._billboards(pose, x, y, np.array((0.12, 0.4)), np.array((0.0, top - 0.3)), np.array((top, top)))
        colours = np.stack((pole_rgb, lamp_rgb), 1).clip(0, 255)
        self._paint(img, polys.reshape(-1, 4, 3), colours.reshape(-1, 3).tolist())

    def _billboards(
        self, pose: Pose, x_m: np.ndarray, y_m: np.ndarray, half_m: np.ndarray, z0_m: np.ndarray, z1_m: np.ndarray
    ) -> np.ndarray:
        """Camera coordinates ``(N, M, 4, 3)`` of upright rectangles at (x, y) ``(N,)``, ``2 * half_m`` wide across
        the view, from z0 to z1 [m] ``(M,)`` each."""
        side = np.array((-1.0, 1.0, 1.0, -1.0))
        ox, oy = -math.sin(pose.heading_rad) * half_m, math.cos(pose.heading_rad) * half_m
        world = np.empty((len(x_m), len(half_m), 4, 3))
        world[..., 0] = x_m[:, None, None] + ox[:, None] * side
        world[..., 1] = y_m[:, None, None] + oy[:, None] * side
        world[..., 2] = np.stack((z0_m, z0_m, z1_m, z1_m), -1)
        rot, offset = self.camera.world_to_camera(pose)
        return (world.reshape(-1, 3) @ rot.T + offset).reshape(world.shape)

    # ------------------------------------------------------------------ overlays

    def _draw_rain(self, img: np.ndarray, rng: np.random.Generator) -> None:
        """Slanted streaks, lighter than the scene, lit by ambient light."""
        count = max(8, self.width * self.height // 450)
        start = rng.random((count, 2)) * self._rain_span  # the draws of rng.uniform((0, 0), (width, height))
        length = rng.uniform(0.03, 0.09, size=count) * self.height
        end = start + length[:, None] * _RAIN_SLANT
        lines = np.rint(np.stack((start, end), axis=1)).astype(np.int32)
        cv2.polylines(img, lines, False, self._rain_rgb, 1, cv2.LINE_8)  # one (count, 2, 2) array: no per-line objects

    def _draw_snow(self, img: np.ndarray, rng: np.random.Generator) -> None:
        """Flakes as 1-px dots, a third of them 2×2 (nearer)."""
        count = max(16, self.width * self.height // 160)
        xs = rng.integers(0, self.width - 1, size=count)
        ys = rng.integers(0, self.height - 1, size=count)
        level = max(self.look.ambient, 0.5)
        colour = np.array((242, 244, 248), dtype=np.float64) * level
        img[ys, xs] = colour.astype(np.uint8)
        big = slice(0, count // 3)
        for dx, dy in ((1, 0), (0, 1), (1, 1)):
            img[ys[big] + dy, xs[big] + dx] = colour.astype(np.uint8)

    def _sensor(self, img: np.ndarray, step: int, rng: np.random.Generator | None) -> np.ndarray:
        """Motion blur (blend of the previous frame, only across consecutive steps) and Gaussian sensor noise."""
        cfg = self.config
        if cfg.motion_blur > 0.0:
            if self._prev is not None and self._prev_step == step - 1:
                img = cv2.addWeighted(img, 1.0 - cfg.motion_blur, self._prev, cfg.motion_blur, 0.0)
            self._prev, self._prev_step = img, step
        if cfg.noise_std > 0.0:
            assert rng is not None  # noise makes the frame seeded
            noise = rng.standard_normal(img.shape, dtype=np.float32)  # in place: one float frame, no temporaries
            noise *= np.float32(cfg.noise_std)
            noise += img
            img = np.clip(noise, 0, 255, out=noise).astype(np.uint8)
        return img
