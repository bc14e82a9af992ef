"""The dashcam: first-person frames of an episode drawn with OpenCV from the ground truth of each step.

Painter's algorithm on a flat world: a precomputed sky/verge background, the road's ground quads (shoulders, lane
surfaces, street-light pools, markings) in layer order, a per-pixel light/haze map for the ground (precomputed, since
the ground seen through a pitched, roll-free camera depends on the pixel only), then road users as shaded boxes from
far to near with their lamps, then precipitation, motion blur and sensor noise. Static geometry is prepared once per
episode; :meth:`Dashcam.render` reads only the :class:`~envs.truth.StepTruth` and never touches the simulation.
The cost is mostly Python per drawn polygon, so everything per-vertex is vectorised with numpy.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from highway_env.road.road import Road
from pydantic import ValidationError

from envs.camera.bodies import Body, body_for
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
        if self._ground_gain is not None:
            cv2.multiply(img, self._ground_gain, dst=img, scale=1.0 / 255.0)
            cv2.add(img, self._ground_add, dst=img)
        self._draw_objects(img, pose, truth)
        rng = np.random.default_rng([self.episode.seed & 0xFFFFFFFF, truth.step & 0xFFFFFFFF])
        if self.look.rain:
            self._draw_rain(img, rng)
        if self.look.snow:
            self._draw_snow(img, rng)
        img = self._sensor(img, truth.step, rng)
        return img

    def _paint(
        self,
        img: np.ndarray,
        polys: np.ndarray,
        colours: list,
        order: np.ndarray | range | list[int],
        runs: np.ndarray | None = None,
    ) -> None:
        """Fill convex polygons ``polys[i]`` (camera coordinates ``(N, K, 3)``, clipped at the near plane) for ``i``
        in ``order``, in that order, with ``colours[i]``. Consecutive polygons with the same ``runs`` id (which must
        not overlap each other) go to OpenCV in one call."""
        pix, valid, clipped = self.camera.pixels(polys, SHIFT)
        order = [i for i in order if valid[i]]
        k = 0
        while k < len(order):
            i = order[k]
            end = k + 1
            if runs is not None:
                while end < len(order) and runs[order[end]] == runs[i]:
                    end += 1
            if end - k == 1:
                cv2.fillConvexPoly(img, clipped.get(i, pix[i]), colours[i], cv2.LINE_8, SHIFT)
            elif clipped:
                cv2.fillPoly(img, [clipped.get(j, pix[j]) for j in order[k:end]], colours[i], cv2.LINE_8, SHIFT)
            else:
                cv2.fillPoly(img, pix[order[k:end]], colours[i], cv2.LINE_8, SHIFT)
            k = end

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
        pts = self.mesh.quads[ids] @ rot[:, :2].T + offset
        self._paint(img, pts, [self._quad_rgb[i] for i in ids], range(len(ids)), self.mesh.strips[ids])

    def _shade(self, pose: Pose, x_m: np.ndarray, y_m: np.ndarray, z_m: np.ndarray) -> tuple[np.ndarray, ...]:
        """Light and haze at world points (arrays [m]): ``(gain (N,), add (N, 3), haze (N,))`` so that a surface of
        colour ``rgb`` there looks ``rgb * gain + add``."""
        look = self.look
        dx, dy = x_m - pose.x_m, y_m - pose.y_m
        c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
        ahead, right = dx * c + dy * s, dy * c - dx * s
        dist = np.sqrt(dx * dx + dy * dy + (z_m - self.config.height_m) ** 2)
        light = np.where(ahead > 0.0, look.illumination(np.maximum(ahead, 1e-3), right), look.ambient)
        haze = look.haze(dist)
        gain = look.contrast * light * (1.0 - haze)
        add = look.contrast * haze[:, None] * self._haze_rgb(light) + (1.0 - look.contrast) * np.array(look.sky_horizon)
        return gain, add, haze

    def _draw_objects(self, img: np.ndarray, pose: Pose, truth: StepTruth) -> None:
        """Street lights, then road users far to near. The polygons of all road users are gathered in draw order and
        projected in one batch, since the cost is Python and numpy call overhead per object, not pixels."""
        self._draw_street_lights(img, pose)
        reach = self.camera.far_m
        c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
        items: list[tuple[float, int, VehicleState]] = []
        for k, actor in enumerate(truth.actors):
            dx, dy = actor.x_m - pose.x_m, actor.y_m - pose.y_m
            d2 = dx * dx + dy * dy
            if d2 <= (reach + actor.length_m) ** 2 and dx * c + dy * s >= -actor.length_m:
                items.append((d2, k, actor))
        if not items:
            return
        items.sort(key=lambda item: (-item[0], item[1]))
        flash = blink_on(truth.time_s)
        rot, offset = self.camera.world_to_camera(pose)
        camera_xyz = np.array((pose.x_m, pose.y_m, self.config.height_m))
        polys, owners, colours, kinds, mats, shifts = [], [], [], [], [], []
        shading = zip(*self._shade(pose, *(np.array([getattr(a, k) for _, _, a in items]) for k in ("x_m", "y_m")),
                                   np.array([0.5 * a.height_m for _, _, a in items])))
        for n, ((_, _, actor), shade) in enumerate(zip(items, shading)):
            body = body_for(actor.kind, actor.length_m, actor.width_m, actor.height_m, tuple(actor.color_rgb))
            ca, sa = math.cos(actor.heading_rad), math.sin(actor.heading_rad)
            local_to_world = np.array(((ca, -sa, 0.0), (sa, ca, 0.0), (0.0, 0.0, 1.0)))
            position = np.array((actor.x_m, actor.y_m, 0.0))
            mats.append(rot @ local_to_world)
            shifts.append(rot @ position + offset)
            eye = local_to_world.T @ (camera_xyz - position)  # the camera in the actor's frame
            local, rgb, kind = self._actor_polygons(actor, body, local_to_world, eye, shade, flash)
            polys.append(local)
            owners.append(np.full(len(local), n))
            colours.append(rgb)
            kinds += kind
        owner = np.concatenate(owners)
        local = np.concatenate(polys)
        cam_polys = np.einsum("nij,nkj->nki", np.stack(mats)[owner], local) + np.stack(shifts)[owner][:, None, :]
        self._paint_objects(img, cam_polys, np.concatenate(colours).clip(0, 255), kinds)

    def _actor_polygons(
        self, actor: VehicleState, body: Body, local_to_world: np.ndarray, eye: np.ndarray, shade: tuple, flash: bool
    ) -> tuple[np.ndarray, np.ndarray, list[int]]:
        """One road user's polygons in its own frame, in draw order, with colours and paint kinds: its mirror image
        on a wet road, its shadow, the seen faces of its boxes (far box first), its lamps' streaks on a wet road,
        its lamps."""
        look = self.look
        seen = body.face_sign * (eye[body.face_axis] - body.face_bound) > 0.0
        lambert = 0.55 + 0.45 * np.clip((body.face_normal @ local_to_world.T) @ _SUN, 0.0, None)
        gain, add, haze = shade
        parts: list[np.ndarray] = []
        rgb: list[np.ndarray] = []
        if look.reflective:  # the low boxes' sides mirrored in the road: they lie "under" everything else
            low = np.flatnonzero(seen & (body.face_axis < 2) & (body.boxes[body.face_part, 4] < 0.5))
            parts.append(body.faces[low] * _MIRROR)
            rgb.append((0.7 * np.array(look.surface) + 0.3 * body.colours[body.face_part[low]]) * gain + add)
        parts.append(body.footprint[None])
        rgb.append((np.array(SHADOW_RGB) * gain + add)[None])
        centres = 0.5 * (body.boxes[:, 0::2] + body.boxes[:, 1::2])
        far_first = np.argsort(-np.linalg.norm(centres - eye, axis=1), kind="stable")
        faces = np.array([5 * p + k for p in far_first for k in range(5) if seen[5 * p + k]], dtype=np.int64)
        parts.append(body.faces[faces])
        rgb.append(body.colours[body.face_part[faces]] * (lambert[faces] * gain)[:, None] + add)
        kinds = [_PLAIN] * sum(len(part) for part in parts)

        lamps = [(i, *self._lamp_state(body.lamps[i].role, actor, flash)) for i in range(len(body.lamps))]
        lamps = [(i, rgb_, lit_) for i, rgb_, lit_ in lamps if rgb_ is not None and seen[body.lamp_face[i]]]
        if lamps:
            index = np.array([i for i, _, _ in lamps])
            emissive = np.array([e for _, _, e in lamps])
            lamp_rgb = np.array([colour for _, colour, _ in lamps], dtype=np.float64)
            veil = 0.6 * haze
            lit = (1.0 - veil) * lamp_rgb + veil * self._lamp_haze
            lamp_rgb = np.where(emissive[:, None], lit, lamp_rgb * gain + add)
            quads = body.lamp_quads[index]
            if look.reflective and emissive.any():  # lit lamps streak down a wet road
                streaks = quads[emissive] * _MIRROR
                z0, z1 = quads[emissive, 0, 2], quads[emissive, 2, 2]
                streaks[:, 2:, 2] = -(z1 + 2.5 * (z1 - z0) + 0.4)[:, None]
                parts.append(streaks)
                rgb.append(lamp_rgb[emissive] * 0.45 + np.array(look.surface) * gain * 0.55)
                kinds += [_PLAIN] * len(streaks)
            parts.append(quads)
            rgb.append(lamp_rgb)
            kinds += [_LAMP if e else _DULL_LAMP for e in emissive]
        return np.concatenate(parts), np.concatenate(rgb), kinds

    def _lamp_state(self, role: str, actor: VehicleState, flash: bool) -> tuple[tuple[int, int, int] | None, bool]:
        """(colour, emissive) of a lamp; colour None = not drawn."""
        look = self.look
        if role == "brake":
            if actor.brake_light:
                return LIT_RGB["brake"], True
            return (LIT_RGB["tail"], True) if look.lights_on else (UNLIT_RGB["brake"], False)
        if role == "cbrake":
            return (LIT_RGB["cbrake"], True) if actor.brake_light else (None, False)
        if role in ("ind_left", "ind_right"):
            side = "left" if role == "ind_left" else "right"
            if flash and actor.indicator in (side, "hazard"):
                return LIT_RGB["ind"], True
            return UNLIT_RGB["ind"], False
        return (LIT_RGB["head"], True) if look.lights_on else (UNLIT_RGB["head"], False)

    def _paint_objects(self, img: np.ndarray, polys: np.ndarray, colours: np.ndarray, kinds: list[int]) -> None:
        """Fill road users' polygons (camera coordinates, draw order). Lamps narrower than 1.5 px become a dot when
        lit (and vanish when dark), so a far brake light is never lost; lit lamps glow at night and in fog."""
        glow = self.look.ambient < 0.7 or self.look.visibility_m < 200.0
        pix, valid, clipped = self.camera.pixels(polys, SHIFT)
        centres = pix.mean(axis=1) / _SCALE
        small = np.ptp(pix, axis=1).max(axis=1) < 1.5 * _SCALE
        rgb = colours.tolist()
        for i in np.flatnonzero(valid).tolist():
            kind = kinds[i]
            poly = clipped.get(i)
            if poly is None:
                poly = pix[i]
                if kind != _PLAIN and small[i]:
                    if kind == _LAMP:
                        x, y = (int(v) for v in np.rint(centres[i]))
                        cv2.circle(img, (x, y), 1 if glow else 0, rgb[i], -1)
                    continue
                if kind == _LAMP and glow:
                    cx = int(np.clip(centres[i, 0], 0, self.width - 1))
                    cy = int(np.clip(centres[i, 1], 0, self.height - 1))
                    halo_rgb = (0.5 * colours[i] + 0.5 * img[cy, cx]).tolist()
                    halo = np.rint(centres[i] * _SCALE + 1.9 * (poly - centres[i] * _SCALE)).astype(np.int32)
                    cv2.fillConvexPoly(img, halo, halo_rgb, cv2.LINE_8, SHIFT)
            cv2.fillConvexPoly(img, poly, rgb[i], cv2.LINE_8, SHIFT)

    def _draw_street_lights(self, img: np.ndarray, pose: Pose) -> None:
        """Poles within range ahead, with their lamps, as billboards facing the camera, far to near, in one batch.

        They stand beyond the shoulder, so they are drawn before (behind) all road users; a pole that should hide
        part of a vehicle farther away near the road edge does not.
        """
        poles = self.mesh.poles
        if not len(poles):
            return
        c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
        dx, dy = poles[:, 0] - pose.x_m, poles[:, 1] - pose.y_m
        d2 = dx * dx + dy * dy
        pick = np.flatnonzero((d2 <= self.camera.far_m**2) & (dx * c + dy * s > 0.0))
        if not len(pick):
            return
        pick = pick[np.argsort(-d2[pick], kind="stable")]
        x, y = poles[pick, 0], poles[pick, 1]
        top = STREET_LIGHT_HEIGHT_M
        gain, add, haze = self._shade(pose, x, y, np.full(len(pick), top / 2))
        pole_rgb = np.array(POLE_RGB) * gain[:, None] + add
        lamp_rgb = (1.0 - 0.6 * haze[:, None]) * np.array(LIT_RGB["street"]) + 0.6 * haze[:, None] * self._lamp_haze
        pole = self._billboards(pose, x, y, 0.12, 0.0, top)
        lamp = self._billboards(pose, x, y, 0.4, top - 0.3, top)
        polys = np.stack((pole, lamp), 1)
        colours = np.stack((pole_rgb, lamp_rgb), 1).clip(0, 255)
        self._paint(img, polys.reshape(-1, 4, 3), colours.reshape(-1, 3).tolist(), range(2 * len(pick)))

    def _billboards(
        self, pose: Pose, x_m: np.ndarray, y_m: np.ndarray, half_m: float, z0_m: float, z1_m: float
    ) -> np.ndarray:
        """Camera coordinates ``(N, 4, 3)`` of upright rectangles at (x, y), ``2 * half_m`` wide across the view,
        from z0 to z1 [m]."""
        ox, oy = -math.sin(pose.heading_rad) * half_m, math.cos(pose.heading_rad) * half_m
        xs = np.stack((x_m - ox, x_m + ox, x_m + ox, x_m - ox), 1)
        ys = np.stack((y_m - oy, y_m + oy, y_m + oy, y_m - oy), 1)
        zs = np.broadcast_to(np.array((z0_m, z0_m, z1_m, z1_m)), xs.shape)
        return self.camera.to_camera(pose, xs, ys, zs)

    # ------------------------------------------------------------------ overlays

    def _draw_rain(self, img: np.ndarray, rng: np.random.Generator) -> None:
        """Slanted streaks, lighter than the scene, lit by ambient light."""
        count = max(8, self.width * self.height // 450)
        start = rng.uniform((0.0, 0.0), (self.width, self.height), size=(count, 2))
        length = rng.uniform(0.03, 0.09, size=count) * self.height
        end = start + np.stack((0.18 * length, length), axis=1)
        lines = np.round(np.stack((start, end), axis=1)).astype(np.int32)
        level = max(self.look.ambient, 0.35)
        colour = tuple(float(v) for v in (np.array((200.0, 205.0, 215.0)) * level))
        cv2.polylines(img, list(lines), False, colour, 1, cv2.LINE_8)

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

    def _sensor(self, img: np.ndarray, step: int, rng: np.random.Generator) -> np.ndarray:
        """Motion blur (blend of the previous frame, only across consecutive steps) and Gaussian sensor noise."""
        cfg = self.config
        if cfg.motion_blur > 0.0:
            if self._prev is not None and self._prev_step == step - 1:
                img = cv2.addWeighted(img, 1.0 - cfg.motion_blur, self._prev, cfg.motion_blur, 0.0)
            self._prev, self._prev_step = img, step
        if cfg.noise_std > 0.0:
            noise = rng.standard_normal(img.shape, dtype=np.float32) * np.float32(cfg.noise_std)
            img = np.clip(img.astype(np.float32) + noise, 0, 255).astype(np.uint8)
        return img
