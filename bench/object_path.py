"""Cost of one closed-loop frame of the shipped anticipators, part by part, on one thread.

For each path it runs a real closed-loop episode's decision steps (a cut-in scenario of the catalogue, at the
scenario camera's 224×224) and times every part separately, median ms per frame:

* ``pixel`` (``model/checkpoints/default``): sim step, dashcam render, simcnn encode (112² resize included),
  detector, crops, crop encoder, box geometry, model step, policy;
* ``objects`` (``model/checkpoints/objects``): sim step, detector, object-list sensor, model step, policy (no frame);
* ``frame-only``: the paper's variant on the same frames — sim step, render, simcnn, a frame-only model step of the
  same width — the baseline of the ratio printed last (target: <= 2 ms per frame).

The model step is ``step_probability``, what :class:`model.learned.LearnedAnticipator` runs each frame (the text
branch's similarities are computed only when asked for).

Run: ``.venv/bin/python bench/object_path.py``.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import torch  # noqa: E402

SCENARIO = ("scenarios/cut-in.yaml", "cut-in-signalled-30m")
CHECKPOINTS = {"pixel": ROOT / "model/checkpoints/default/model.safetensors",
               "objects": ROOT / "model/checkpoints/objects/model.safetensors"}


class Timer:
    """Per-part wall times [ms] of the frames of one run."""

    def __init__(self) -> None:
        self.parts: dict[str, list[float]] = {}

    def __call__(self, part: str, fn, *args):
        t0 = time.perf_counter()
        out = fn(*args)
        self.parts.setdefault(part, []).append((time.perf_counter() - t0) * 1e3)
        return out

    def medians(self) -> dict[str, float]:
        return {k: statistics.median(v) for k, v in self.parts.items()}


def run(path: str, repeats: int = 3) -> dict[str, float]:
    """Median ms per frame of each part of ``path`` over ``repeats`` episodes."""
    from envs.camera.dashcam import Dashcam
    from envs.camera.detector import Detector, det_array, track_array
    from envs.scenario_env import ScenarioEnv
    from envs.sensors import ObjectSensor
    from envs.suite import load_suite
    from model.checkpoint import load_checkpoint
    from model.dual_branch import DualBranchConfig, DualBranchModel
    from model.learned import LearnedAnticipator
    from model.objects import BoxTracks, crop_objects, object_features, pad_slots, sensor_features, with_ego
    from policies import make_policy

    suite = load_suite(ROOT / SCENARIO[0])
    scenario = next(s for s in suite.scenarios if s.id == SCENARIO[1])
    timer = Timer()
    if path == "frame-only":
        pixel = load_checkpoint(CHECKPOINTS["pixel"]).model
        cfg = DualBranchConfig(input_dim=1024, hidden_dim=pixel.config.hidden_dim, num_heads=pixel.config.num_heads,
                               window=pixel.config.window, text_dim=pixel.config.text_dim)
        model = DualBranchModel(cfg, pixel.text_embeddings).eval()
        ant = LearnedAnticipator.from_checkpoint(CHECKPOINTS["pixel"])
        encoder = ant.encoder
    else:
        ant = LearnedAnticipator.from_checkpoint(CHECKPOINTS["pixel" if path == "pixel" else "objects"])
    torch.set_num_threads(1)
    for rep in range(repeats):
        env = ScenarioEnv(scenario)
        _, info = env.reset(seed=rep)
        truth, episode = info["truth"], info["episode"]
        policy = make_policy("warning-aeb")
        policy.reset(episode, ant.operating_point)
        cam = Dashcam(env.unwrapped.road, episode)
        det, sensor = Detector(episode), ObjectSensor(episode)
        tracks = BoxTracks(det.width, det.height, episode.fps)
        (model if path == "frame-only" else ant.model).reset()
        done = False
        while not done:
            if path != "objects":
                frame = timer("render", cam.render, truth)
                feat = torch.from_numpy(timer("simcnn", (encoder if path == "frame-only" else ant.encoder).encode,
                                              frame)[0])
            if path == "frame-only":
                prob = timer("model step", model.step_probability, feat)
            else:
                dets = timer("detector", det.detect, truth)
                boxes = det_array(dets)
                ids = track_array(dets)
                if path == "pixel":
                    crops = timer("crops", crop_objects, frame, boxes[: len(dets), :4])
                    app = timer("crop encoder", ant.crop_encoder.encode, crops)
                    geo = timer("box geometry", tracks.update, boxes, ids)
                    slots = object_features(geo, pad_slots(app, ant.crop_encoder.dim))[: max(1, len(dets))]
                    prob = timer("model step", ant.model.step_probability, feat, torch.from_numpy(slots))
                else:
                    states = timer("sensor", sensor.measure, truth, dets)
                    slots = sensor_features(pad_slots(states, 7), boxes)[: max(1, len(dets))]
                    if ant.ego:  # the second design's slots end with the ego's speed and acceleration
                        slots = with_ego(slots, np.array((truth.ego.speed_ms, truth.ego.accel_ms2)))
                    prob = timer("model step", ant.model.step_probability, None, torch.from_numpy(slots))
            decision = timer("policy", policy.step, truth, prob)
            _, _, term, trunc, info = timer("sim step", env.step, np.array([decision.brake_demand_ms2], np.float32))
            truth, done = info["truth"], term or trunc
        env.close()
    return timer.medians()


def main() -> None:
    results = {path: run(path) for path in ("frame-only", "pixel", "objects")}
    for path, parts in results.items():
        total = sum(parts.values())
        detail = " + ".join(f"{k} {v:.2f}" for k, v in parts.items())
        print(f"{path:10s} {total:6.2f} ms/frame = {detail}")
    base = sum(results["frame-only"].values())
    for path in ("pixel", "objects"):
        print(f"ratio {path} / frame-only: {sum(results[path].values()) / base:.2f}x")


if __name__ == "__main__":
    main()
