"""Simulator clips: baseline rollouts of randomised scenarios → fixed-length dashcam clips with labels.

Each episode is rolled out once without intervention (the ego's nominal driver only). A rollout that ends in
contact gives a **positive** clip, any other a **negative** one, whatever the scenario's ``expect`` says. Clips
hold ``frames`` frames at ``fps`` (the scenario's decision rate must equal it):

* ``dad`` alignment — first contact at frame ``DAD_TOA`` (90 of 100, as in DAD). The simulation stops at contact,
  so the frames after it repeat the contact frame; a rollout that collides before frame 90 repeats its first frame
  at the start (``meta["padded_start"]`` counts those).
* ``ccd`` alignment — contact at a seeded random frame within the last 2 s of the clip (CCD's convention); the
  frames after it repeat the contact frame.
* negatives — the window around the rollout's most critical moment (smallest TTC, else smallest gap), its end a
  seeded 0–1 s after that moment, so look-alikes are seen at their closest.

Frames are rendered by the dashcam at the scenario's camera size and resized with ``cv2.INTER_AREA`` to
``size`` × ``size`` (the simcnn input: the closed loop feeds the encoder the same resize), stored uint8 in
compressed npz files with per-frame ground-truth :data:`model.datasets.sim.SIGNALS` and a JSON ``meta``. The same
suites, episode count and seed give the same bytes; an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import zipfile
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from envs.camera import blink_on
from envs.camera.detector import MAX_OBJECTS, Detector, det_array, track_array
from envs.errors import InputError
from envs.loop import episode_steps
from envs.scenario import Scenario
from envs.sensors import STATE_FIELDS, ObjectSensor, relative_state
from envs.suite import Suite
from envs.truth import StepTruth
from model.datasets.sim import (
    GENERATION_FILE,
    LEAD_RANGE_M,
    NEAR_RANGE_M,
    OBJECT_KEYS,
    SIGNALS,
    clip_files,
    load_sim,
    read_clip,
    split_dir,
)
from model.objects import CROP_PX, crop_objects, pad_slots
from testbed.pool import check_workers, run_pool

ALIGNS = ("dad", "ccd")
CLIP_FORMAT = 3
"""Version of the clip file layout (2: object slots — boxes, tracks, crops, sensor readings — beside the frames;
3: the ego's own speed and acceleration per frame, ``ego``)."""
DAD_TOA = 90
"""Contact frame of a ``dad``-aligned positive (0-based)."""
CCD_LAST_S = 2.0
"""``ccd``: contact falls within the last this-many seconds of the clip [s]."""
NEGATIVE_AFTER_S = 1.0
"""Negatives: by default the clip ends up to this long after the most critical moment [s]."""


@dataclass(frozen=True)
class ClipSpec:
    """Shape of the generated clips.

    :param fps: clip frame rate [Hz]; every scenario must run at it
    :param frames: frames per clip
    :param align: ``dad`` (contact at frame 90 of 100) or ``ccd`` (contact in the last 2 s)
    :param size: stored frame width and height [px]
    :param negative_after_s: a negative clip ends a seeded 0..this many seconds after the rollout's most critical
        moment [s]; longer spans show the model more of what follows a near miss (a stopped queue, a cleared
        junction), which the closed loop runs through too
    """

    fps: int = 20
    frames: int = 100
    align: str = "dad"
    size: int = 112
    negative_after_s: float = NEGATIVE_AFTER_S

    def __post_init__(self) -> None:
        if self.align not in ALIGNS:
            raise InputError(f"must be one of {', '.join(ALIGNS)} (got {self.align!r})", field="--align")
        if not 1 <= self.fps <= 240:
            raise InputError(f"must be in 1..240 (got {self.fps})", field="--fps")
        if self.size < 16:
            raise InputError(f"must be >= 16 (got {self.size})", field="--size")
        if not 0.0 <= self.negative_after_s <= 60.0:
            raise InputError(f"must be in 0..60 (got {self.negative_after_s})", field="negative_after_s")
        need = DAD_TOA + 1 if self.align == "dad" else int(round(CCD_LAST_S * self.fps)) + 1
        if self.frames < need:
            raise InputError(f"must be >= {need} for align={self.align} at {self.fps} fps (got {self.frames})",
                             field="--frames")

    @property
    def contact_range(self) -> tuple[int, int]:
        """Inclusive range of the contact frame of a positive clip."""
        if self.align == "dad":
            return DAD_TOA, DAD_TOA
        return self.frames - int(round(CCD_LAST_S * self.fps)), self.frames - 1


@dataclass(frozen=True)
class ClipJob:
    """One clip to generate: scenario, episode seed, and the clip's index and id within its split."""

    index: int
    scenario: Scenario
    seed: int

    @property
    def clip_id(self) -> str:
        return f"{self.index:05d}_{self.scenario.suite}_{self.scenario.simulation_hash()[:8]}"


def plan_clips(suites: Sequence[Suite], episodes: int | None, seed: int = 0) -> list[ClipJob]:
    """The clips of a split: scenarios shuffled (seeded) within each (suite, family) group, then interleaved
    round-robin over the groups, so that any prefix covers every family and entry; ``episodes`` beyond the number of
    scenarios cycles through them again with new seeds.

    :param episodes: clips to plan (None = one per scenario)
    :param seed: offset of every episode seed (the held-out split uses another one)
    """
    groups: dict[tuple[str, str], list[Scenario]] = defaultdict(list)
    for suite in suites:
        for scenario in suite.scenarios:
            groups[(suite.suite, scenario.family)].append(scenario)
    if not groups:
        raise InputError("the suites hold no scenarios", field="--suite")
    order: list[Scenario] = []
    rng = np.random.default_rng(seed)
    queues = [[group[k] for k in rng.permutation(len(group))] for group in groups.values()]
    while any(queues):
        for q in queues:
            if q:
                order.append(q.pop(0))
    n = len(order) if episodes is None else episodes
    if n < 1:
        raise InputError(f"must be >= 1 (got {n})", field="--episodes")
    return [ClipJob(i, order[i % len(order)], seed + order[i % len(order)].seed + i) for i in range(n)]


# ------------------------------------------------------------------------------------------------ signals


def frame_signals(truth: StepTruth) -> np.ndarray:
    """The ground-truth :data:`SIGNALS` of one decision step (ego frame: x ahead, y to the right)."""
    ego = truth.ego
    c, s = math.cos(ego.heading_rad), math.sin(ego.heading_rad)
    out = np.zeros(len(SIGNALS), dtype=np.float32)
    lead = truth.lead
    if lead is not None and truth.gap_m < LEAD_RANGE_M:
        out[0] = 1.0
        out[1] = 10.0 / (10.0 + truth.gap_m)
        out[2] = float(lead.brake_light)
        out[3] = min(1.0 / truth.ttc_s, 2.0) if truth.ttc_s > 0 else 2.0  # 1/inf = 0: not closing
    near, near_dx, near_dy = None, math.inf, 0.0
    for actor in truth.actors:
        dx = (actor.x_m - ego.x_m) * c + (actor.y_m - ego.y_m) * s
        dy = -(actor.x_m - ego.x_m) * s + (actor.y_m - ego.y_m) * c
        rel_heading = abs(math.remainder(actor.heading_rad - ego.heading_rad, math.tau))
        if 0.0 < dx < 50.0 and abs(dy) < 25.0 and math.pi / 6 < rel_heading < 5 * math.pi / 6:
            out[8] = 1.0
        if 0.0 < dx < NEAR_RANGE_M and abs(dy) < 6.0 and dx < near_dx:
            near, near_dx, near_dy = actor, dx, dy
    if near is not None:
        out[4] = 1.0
        out[5] = float(np.clip(near_dy / 4.0, -1.0, 1.0))
        out[6] = 10.0 / (10.0 + near_dx)
        toward = "left" if near_dy > 0.5 else "right" if near_dy < -0.5 else None
        flashing = near.indicator == "hazard" or (toward is not None and near.indicator == toward)
        out[7] = float(flashing and blink_on(truth.time_s))
    return out


def ego_state(truth: StepTruth) -> tuple[float, float]:
    """What the ego knows of itself at a decision step (its CAN bus): :data:`model.objects.EGO_FIELDS`."""
    return truth.ego.speed_ms, truth.ego.accel_ms2


def object_slots(frame: np.ndarray, truth: StepTruth, dets: tuple, states: np.ndarray) -> dict[str, np.ndarray]:
    """One frame's object arrays (:data:`OBJECT_KEYS`, :data:`MAX_OBJECTS` slots): DAD-layout boxes, tracker ids,
    crops of the full-size frame, the object-list sensor's readings and the exact relative states (pretraining
    targets; zero for false positives)."""
    det = det_array(dets)
    exact = [relative_state(truth, truth.actor(d.actor_id)) if d.actor_id else np.zeros(len(STATE_FIELDS), np.float32)
             for d in dets]
    return {
        "det": det,
        "tracks": track_array(dets),
        "crops": pad_crops(crop_objects(frame, det[: len(dets), :4])),
        "sensor": pad_slots(states, len(STATE_FIELDS)),
        "object_truth": pad_slots(exact, len(STATE_FIELDS)),
    }


def pad_crops(crops: np.ndarray) -> np.ndarray:
    """K crops → :data:`MAX_OBJECTS` crops (zero crops appended)."""
    out = np.zeros((MAX_OBJECTS, CROP_PX, CROP_PX, 3), np.uint8)
    out[: len(crops)] = crops[:MAX_OBJECTS]
    return out


# ------------------------------------------------------------------------------------------------- window


def critical_step(truths: Sequence[StepTruth]) -> int:
    """Step of the smallest finite TTC to an in-path lead, else of the smallest gap, else the last step."""
    ttcs = [t.ttc_s if math.isfinite(t.ttc_s) else math.inf for t in truths]
    if math.isfinite(min(ttcs)):
        return int(np.argmin(ttcs))
    gaps = [t.gap_m for t in truths]
    if math.isfinite(min(gaps)):
        return int(np.argmin(gaps))
    return len(truths) - 1


def clip_window(truths: Sequence[StepTruth], spec: ClipSpec, rng: np.random.Generator) -> tuple[list[int], int, dict]:
    """(step index of every clip frame, toa, window facts) for a rollout; steps repeat where the clip pads."""
    t = spec.frames
    contact = next((i for i, tr in enumerate(truths) if tr.collided), None)
    if contact is not None:
        lo, hi = spec.contact_range
        toa = int(rng.integers(lo, hi + 1))
        start = contact - toa
        steps = [min(max(start + k, 0), contact) for k in range(t)]
        return steps, toa, {"contact_step": contact, "padded_start": max(-start, 0), "padded_end": t - 1 - toa}
    critical = critical_step(truths)
    end = min(critical + int(rng.integers(0, int(round(spec.negative_after_s * spec.fps)) + 1)), len(truths) - 1)
    end = max(end, min(t - 1, len(truths) - 1))
    start = end - t + 1
    steps = [min(max(start + k, 0), len(truths) - 1) for k in range(t)]
    return steps, t + 1, {"critical_step": critical, "padded_start": max(-start, 0),
                          "padded_end": max(start + t - len(truths), 0)}


def make_clip(job: ClipJob, spec: ClipSpec) -> dict:
    """Roll out one job and build its clip arrays: ``frames``, ``signals``, ``label``, ``toa``, ``fps``, ``meta``."""
    sc = job.scenario
    if sc.fps != spec.fps:
        raise InputError(f"runs at {sc.fps} fps but clips are {spec.fps} fps", file=sc.suite, field=f"{sc.id}.fps")
    run = list(episode_steps(sc, job.seed))  # the baseline: no intervention
    truths = [step.truth for step in run]
    rng = np.random.default_rng([job.seed, job.index, 0x5C1])
    steps, toa, facts = clip_window(truths, spec, rng)
    camera = run[0].frames.camera
    detector, sensor = Detector(run[0].episode, camera.width, camera.height), ObjectSensor(run[0].episode)
    rendered: dict[int, np.ndarray] = {}
    objects: dict[int, dict[str, np.ndarray]] = {}
    for step in range(steps[-1] + 1):  # detector from step 0 and frames in order, as in the closed loop
        dets = detector.detect(truths[step])
        states = sensor.measure(truths[step], dets)
        if step < steps[0]:
            continue
        frame = run[step].frame()
        rendered[step] = cv2.resize(frame, (spec.size, spec.size), interpolation=cv2.INTER_AREA)
        objects[step] = object_slots(frame, truths[step], dets, states)
    contact = truths[-1].collision
    meta = {
        "clip_id": job.clip_id, "scenario_id": sc.id, "suite": sc.suite, "family": sc.family, "seed": job.seed,
        "conditions": sc.conditions.model_dump(), "params": dict(sc.params), "scenario_hash": sc.content_hash(),
        "align": spec.align, "steps": [steps[0], steps[-1]], **facts,
        "impact_speed_ms": None if contact is None else round(contact.impact_speed_ms, 4),
        "min_ttc_s": round(min(t.ttc_s for t in truths), 4) if math.isfinite(min(t.ttc_s for t in truths)) else None,
    }
    return {
        "frames": np.stack([rendered[s] for s in steps]),
        "signals": np.stack([frame_signals(truths[s]) for s in steps]),
        "ego": np.array([ego_state(truths[s]) for s in steps], dtype=np.float32),
        **{key: np.stack([objects[s][key] for s in steps]) for key in OBJECT_KEYS},
        "frame_size": np.array((camera.width, camera.height), dtype=np.int64),
        "label": np.int64(contact is not None),
        "toa": np.int64(toa),
        "fps": np.float64(spec.fps),
        "meta": np.array(json.dumps(meta, sort_keys=True)),
    }


def write_clip(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write a clip as an npz (deflate level 1: most of ``savez_compressed``'s ratio at a fraction of its time),
    atomically, so a crash never leaves a half-written clip that resume would trust."""
    tmp = path.with_name(f".{path.stem}.tmp.npz")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for key, value in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(value), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))  # fixed stamp: same bytes
            zf.writestr(info, buf.getvalue(), compress_type=zipfile.ZIP_DEFLATED, compresslevel=1)
    os.replace(tmp, path)


def _generate_one(args: tuple[ClipJob, ClipSpec, Path]) -> tuple[str, int]:
    job, spec, folder = args
    arrays = make_clip(job, spec)
    write_clip(folder / f"{job.clip_id}.npz", arrays)
    return job.clip_id, int(arrays["label"])


# ---------------------------------------------------------------------------------------------- a split


def generation_identity(suites: Sequence[Suite], spec: ClipSpec, episodes: int | None, seed: int) -> dict:
    """Everything the clips of a split depend on; its hash names the data config in checkpoints."""
    ident = {
        "clip_format": CLIP_FORMAT, "clip_spec": asdict(spec), "episodes": episodes, "seed": seed,
        "suites": [{"suite": s.suite, "scenarios": [sc.simulation_hash() for sc in s.scenarios]} for s in suites],
    }
    ident["sha256"] = hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()
    return ident


def generate_clips(
    suites: Sequence[Suite],
    out: str | Path,
    split: str = "train",
    spec: ClipSpec = ClipSpec(),
    episodes: int | None = None,
    seed: int = 0,
    workers: int = 1,
    on_clip: Callable[[str, int], None] | None = None,
) -> dict:
    """Generate (or resume) split ``split`` under ``out``; returns its summary (clips, positives, identity).

    :param episodes: clips to generate (None = one per scenario)
    :param seed: episode-seed offset of this split
    :param workers: processes (the clips are identical for any number)
    :param on_clip: called with (clip id, label) after each clip, resumed ones included (e.g. a progress bar)
    """
    check_workers(workers)
    folder = split_dir(out, split)
    folder.mkdir(parents=True, exist_ok=True)
    jobs = plan_clips(suites, episodes, seed)
    identity = generation_identity(suites, spec, episodes, seed)
    ident_file = folder / GENERATION_FILE
    if ident_file.is_file():
        old = json.loads(ident_file.read_text())
        if old.get("sha256") != identity["sha256"]:
            raise InputError("holds clips generated with other suites, spec, episodes or seed; use a new --out",
                             file=str(folder), field="--out")
    else:
        ident_file.write_text(json.dumps(identity, indent=1, sort_keys=True))
    planned = {job.clip_id for job in jobs}
    stray = [p.name for p in clip_files(folder) if p.stem not in planned]
    if stray:
        raise InputError(f"holds clips this plan does not make (e.g. {stray[0]})", file=str(folder), field="--out")
    labels: dict[str, int] = {}
    todo = []
    for job in jobs:
        path = folder / f"{job.clip_id}.npz"
        if path.is_file():
            labels[job.clip_id] = int(read_clip(path, ("label",))["label"])
            if on_clip:
                on_clip(job.clip_id, labels[job.clip_id])
        else:
            todo.append(job)

    def finish(clip_id: str, label: int) -> None:
        labels[clip_id] = label
        if on_clip:
            on_clip(clip_id, label)

    run_pool(_generate_one, [(job, spec, folder) for job in todo], workers, lambda done: finish(*done))
    return {"split": split, "folder": str(folder), "clips": len(labels), "positives": sum(labels.values()),
            "generated": len(todo),
            "identity": identity}


# ------------------------------------------------------------------------------------------------- export

EXPORT_FORMATS = ("dad", "paper")
DAD_SLOTS = 20
"""UString's DAD files hold 20 feature slots per frame: the full frame (slot 0) and 19 object boxes."""


def export_clips(dataset: str | Path, split: str, fmt: str, out: str | Path, features: str | None = "auto",
                 phase: str | None = None) -> dict:
    """Export a split's per-frame features for models written for DAD.

    * ``dad`` — UString/DSTA's DAD layout ``OUT/vgg16_features/<phase>/bNNN_XXXXXX.npz`` with ``data`` T×20×D
      (slot 0 the frame feature; the 19 object slots zero, the simulator has no detector), ``det`` T×19×6 zeros,
      ``labels`` one-hot, ``ID``. DAD has no toa field (every accident is at frame 90), so only ``dad``-aligned
      100-frame clips can be exported this way.
    * ``paper`` — the Dual-Branch paper's ``OUT/<phase>/{positive,negative}/<clip>.npz`` with ``ffeat`` T×D,
      ``label``, ``id`` and ``toa``.

    :param phase: folder name ``training`` / ``testing``; default from the split (``train`` → ``training``,
        ``test`` → ``testing``)
    """
    if fmt not in EXPORT_FORMATS:
        raise InputError(f"must be one of {', '.join(EXPORT_FORMATS)} (got {fmt!r})", field="--format")
    phase = phase or {"train": "training", "test": "testing"}.get(split)
    if phase not in ("training", "testing"):
        raise InputError(f"cannot tell training from testing for split {split!r}: pass --phase", field="--phase")
    ds = load_sim(dataset, split, features=features)
    if ds.encoder is None:
        raise InputError("export needs extracted features (testbed dataset features ...)", file=str(ds.root),
                         field="--features")
    out = Path(out)
    written = 0
    for index, rec in enumerate(ds.records):
        item = ds[index]
        feats = item.features
        assert feats is not None  # the dataset has an encoder: every item carries its features
        if fmt == "dad":
            if item.num_frames != 100 or (item.label == 1 and item.toa != DAD_TOA):
                raise InputError(f"DAD needs 100-frame clips with contact at frame {DAD_TOA} "
                                 f"(clip {item.id}: {item.num_frames} frames, toa {item.toa}); generate with --align dad",
                                 file=str(rec.source), field="--format")
            vid = f"b{index // 10 + 1:03d}_{index:06d}"
            data = np.zeros((item.num_frames, DAD_SLOTS, feats.shape[1]), dtype=np.float32)
            data[:, 0] = feats
            path = out / "vgg16_features" / phase / f"{vid}.npz"
            arrays: dict[str, Any] = {"data": data, "det": np.zeros((item.num_frames, DAD_SLOTS - 1, 6), dtype=np.float32),
                      "labels": np.array([1 - item.label, item.label], dtype=np.float32), "ID": np.array(vid)}
        else:
            path = out / phase / ("positive" if item.label else "negative") / f"{item.id}.npz"
            arrays = {"ffeat": feats, "label": np.int64(item.label), "id": np.array(item.id),
                      "toa": np.int64(item.toa)}
        path.parent.mkdir(parents=True, exist_ok=True)
        write_clip(path, arrays)
        written += 1
    return {"format": fmt, "out": str(out), "phase": phase, "clips": written, "encoder": ds.encoder}
