"""Cost of one closed-loop frame of the shipped anticipators, part by part, on one thread.

For each path it runs a real closed-loop episode (a cut-in scenario of the catalogue, at the scenario camera's
224×224) through the one episode loop (:func:`envs.loop.episode_steps`, as ``testbed run`` does) and times every
part separately, median ms per frame:

* ``pixel`` (``model/checkpoints/default``): sim step, dashcam render, detector, crops, crop encoder, box geometry,
  state estimator, model step, policy (its third design reads no frame feature);
* ``objects`` (``model/checkpoints/objects``): sim step, detector, object-list sensor, model step, policy (no frame);
* ``frame-only``: the paper's variant on the same frames — sim step, render, simcnn (112² resize included; seeded
  weights, which cost what trained ones do), a frame-only model step of the same width — the baseline of the ratio
  printed last (target: <= 2 ms per frame).

The model step is ``step_probability``, what :class:`model.learned.LearnedAnticipator` runs each frame (the text
branch's similarities are computed only when asked for).

The parts are timed by wrapping the callables the loop and the anticipator already call (:class:`Timer.wrap`), so
what is measured is the shipped code path, not a copy of it.

Run: ``.venv/bin/python bench/object_path.py``.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from contextlib import contextmanager
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import torch  # noqa: E402

SCENARIO = ("scenarios/cut-in.yaml", "cut-in-signalled-30m")
CHECKPOINTS = {"pixel": ROOT / "model/checkpoints/default/model.safetensors",
               "objects": ROOT / "model/checkpoints/objects/model.safetensors"}


class Timer:
    """Per-part wall times [ms] of the frames of one run."""

    def __init__(self) -> None:
        self.parts: dict[str, list[float]] = {}

    def wrap(self, part: str, fn):
        """``fn`` timed under ``part`` on every call."""
        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            out = fn(*args, **kwargs)
            self.parts.setdefault(part, []).append((time.perf_counter() - t0) * 1e3)
            return out
        return timed

    def medians(self) -> dict[str, float]:
        return {k: statistics.median(v) for k, v in self.parts.items()}


@contextmanager
def timed_class_methods(timer: Timer, methods: dict[str, tuple[type, str]]):
    """Time ``cls.name`` for every ``part: (cls, name)`` while the block runs (the env's step and the dashcam's
    render are built inside the loop, so their classes are wrapped, and restored after)."""
    saved = {part: (cls, name, getattr(cls, name)) for part, (cls, name) in methods.items()}
    try:
        for part, (cls, name, fn) in saved.items():
            setattr(cls, name, timer.wrap(part, fn))
        yield
    finally:
        for cls, name, fn in saved.values():
            setattr(cls, name, fn)


def _instrument(ant, path: str, timer: Timer) -> None:
    """Wrap the anticipator's encoders, model step and (at each reset) its per-episode detector, sensor and
    tracks."""
    import model.learned as learned

    if ant.encoder is not None:
        ant.encoder.encode = timer.wrap("simcnn", ant.encoder.encode)
    if ant.crop_encoder is not None:
        ant.crop_encoder.encode = timer.wrap("crop encoder", ant.crop_encoder.encode)
    if ant.state_estimator is not None:
        ant.state_estimator.slots = timer.wrap("state estimator", ant.state_estimator.slots)
    ant.model.step_probability = timer.wrap("model step", ant.model.step_probability)
    reset = ant.reset

    def reset_and_wrap(episode):
        reset(episode)
        if ant.objects is not None:
            ant.detector.detect = timer.wrap("detector", ant.detector.detect)
            ant.tracks.update = timer.wrap("box geometry", ant.tracks.update)
            if ant.sensor is not None:
                ant.sensor.measure = timer.wrap("sensor", ant.sensor.measure)
    ant.reset = reset_and_wrap
    if path == "pixel":
        learned.crop_objects = timer.wrap("crops", learned.crop_objects)


def run(path: str, repeats: int = 3) -> dict[str, float]:
    """Median ms per frame of each part of ``path`` over ``repeats`` episodes."""
    import model.learned as learned
    from envs.camera.dashcam import Dashcam
    from envs.loop import episode_steps
    from envs.scenario_env import ScenarioEnv
    from envs.suite import load_suite
    from model.checkpoint import load_checkpoint
    from model.dual_branch import DualBranchConfig, DualBranchModel
    from model.encoders.frame import SimCNNEncoder
    from model.learned import LearnedAnticipator
    from policies import make_policy

    scenario = load_suite(ROOT / SCENARIO[0]).get(SCENARIO[1])
    timer = Timer()
    ant = LearnedAnticipator.from_checkpoint(CHECKPOINTS["objects" if path == "objects" else "pixel"])
    if path == "frame-only":
        pixel = load_checkpoint(CHECKPOINTS["pixel"]).model
        cfg = DualBranchConfig(input_dim=1024, hidden_dim=pixel.config.hidden_dim, num_heads=pixel.config.num_heads,
                               window=pixel.config.window, text_dim=pixel.config.text_dim)
        ant = LearnedAnticipator(DualBranchModel(cfg, pixel.text_embeddings), SimCNNEncoder(seed=0), ant.fps,
                                 "frame-only")
    crop_objects = learned.crop_objects
    _instrument(ant, path, timer)
    torch.set_num_threads(1)
    policy = make_policy("warning-aeb")
    policy.step = timer.wrap("policy", policy.step)  # type: ignore[method-assign]
    try:
        with timed_class_methods(timer, {"sim step": (ScenarioEnv, "step"), "render": (Dashcam, "render")}):
            for rep in range(repeats):
                for _ in episode_steps(scenario, seed=rep, anticipator=ant, policy=policy):
                    pass
    finally:
        learned.crop_objects = crop_objects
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
