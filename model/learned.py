"""``model:<checkpoint>`` as a closed-loop anticipator: frame → encoders → streaming step → P(accident).

Four kinds of checkpoint run here, told apart by their metadata:

* frame-only (the paper's variant): the frame encoder's feature of each frame;
* ``pixel`` objects: that feature plus, per object the detector sensor model reports (:mod:`envs.camera.detector`),
  its box geometry over time and the crop encoder's feature of its crop of the frame (:mod:`model.objects`);
* ``estimated`` objects: the pixel slots through the state estimator (:mod:`model.encoders.state`), which reads off
  each box and crop what the object-list sensor would report, in the ``sensor`` layout;
* ``sensor`` objects (the perception-free ``objects`` reference): per detected object the object-list sensor's noisy
  range, range rate, lateral offset, lateral speed and lamp flags (:mod:`envs.sensors`); no frame is rendered.

The detector and the sensor are seeded by the episode, so a closed-loop run and the clip generated from the same
rollout see the same boxes and readings. A checkpoint trained with the ego's own speed and acceleration
(``objects.ego`` in its metadata) gets them from the ego's state, as a car's CAN bus gives them. A checkpoint whose
operating point was chosen in the closed loop (``operating_point`` in its metadata) warns by it unless the policy's
keys say otherwise, and reads the probability its ``readout`` names (the paper's P(accident), or a look-ahead head).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import torch

from envs.camera.detector import Detector, det_array, track_array
from envs.errors import InputError
from envs.sensors import STATE_FIELDS, ObjectSensor
from envs.truth import EpisodeInfo, StepTruth
from model.anticipator import Anticipator, OperatingPoint
from model.checkpoint import Checkpoint, load_checkpoint
from model.datasets.sim import OBJECT_KINDS
from model.dual_branch import READOUTS
from model.encoders.crop import CropEncoder
from model.encoders.frame import FrameEncoder, SimCNNEncoder, get_frame_encoder
from model.encoders.state import StateEstimator
from model.objects import BoxTracks, crop_objects, object_features, pad_slots, sensor_features, with_ego

PIXEL_KINDS = ("pixel", "estimated")
"""Object kinds read off the rendered frame (boxes and crops)."""


class LearnedAnticipator(Anticipator):
    """A trained Dual-Branch checkpoint run online.

    ``threshold`` is the stored closed-loop operating point's, else the learned τ in probability space, σ(τ): the
    model's P(accident) reaches it exactly when the threshold-adjusted accident logit beats the non-accident one.
    ``fps`` is the clip rate it was trained at. ``vgg16`` costs 30-40 ms a frame on a CPU with native bf16 (see
    :mod:`model.encoders.compute`), several times that in fp32 on an AVX2 CPU; ``simcnn`` about 1 ms.
    """

    def __init__(self, model, encoder: FrameEncoder | None, fps: float, name: str, objects: str | None = None,
                 crop_encoder=None, point: OperatingPoint | None = None, ego: bool = False,
                 readout: str = READOUTS[0], state_estimator: StateEstimator | None = None) -> None:
        self.model = model.eval()
        self.encoder = encoder
        self.fps = int(round(fps)) if float(fps).is_integer() else fps  # type: ignore[assignment]
        self.objects = objects
        self.crop_encoder = crop_encoder
        self.threshold = model.threshold_probability if point is None else point.threshold
        self._point = point
        self.name = name
        self.needs_frames = model.config.input_dim > 0 or objects in PIXEL_KINDS
        self.state_estimator = state_estimator
        self.ego = ego
        self.readout = readout

    @property
    def operating_point(self) -> OperatingPoint:
        if self._point is None:
            return OperatingPoint(self.threshold)
        return OperatingPoint(self.threshold, self._point.k, self._point.n, self._point.hold_s)

    @classmethod
    def from_checkpoint(cls, path: str | Path, vgg16_weights: str = "", threshold: float | None = None,
                        readout: str | None = None) -> "LearnedAnticipator":
        """Load ``path``.

        :param vgg16_weights: VGG-16 weights file for vgg16 checkpoints ("" = torchvision's cache)
        :param threshold: warning threshold in probability space instead of the stored one (another operating point)
        :param readout: probability the warnings read instead of the stored one (:data:`model.dual_branch.READOUTS`)
        """
        if threshold is not None and not 0.0 < threshold < 1.0:
            raise InputError(f"must be in (0, 1) (got {threshold})", field="threshold", file=f"model:{path}")
        ckpt = load_checkpoint(path)
        objects = (ckpt.meta.get("objects") or {}).get("kind")
        if objects not in (None, *OBJECT_KINDS):
            raise InputError(f"object slots of kind {objects!r} cannot run in the closed loop (only "
                             f"{', '.join(OBJECT_KINDS)})", file=str(path), field="objects")
        encoder = _frame_encoder(ckpt, path, vgg16_weights) if ckpt.model.config.input_dim else None
        crop_encoder = state_estimator = None
        if objects in PIXEL_KINDS:
            crop_encoder = CropEncoder(state_dict=_encoder_part(ckpt, path, "crop", "crop encoder"))
        if objects == "estimated":
            state_estimator = StateEstimator(state_dict=_encoder_part(ckpt, path, "state", "state estimator"))
        if ckpt.encoder != "vgg16" or not ckpt.model.config.input_dim:
            torch.set_num_threads(1)  # per-frame tiny ops: intra-op threads only add synchronisation
        # VGG-16's convolutions (15 GFLOPs a frame) are worth every core torch is given
        stored = ckpt.meta.get("operating_point")
        point = None
        if stored is not None:
            try:
                point = OperatingPoint(float(stored["threshold"]), int(stored["k"]), int(stored["n"]),
                                       float(stored["hold_s"]))
            except (KeyError, TypeError, ValueError) as err:
                raise InputError(f"bad operating_point metadata: {err}", file=str(path), field="operating_point") from None
        readout = readout or str(ckpt.meta.get("readout") or READOUTS[0])
        if readout not in READOUTS or (readout != READOUTS[0] and not ckpt.model.config.aux_dim):
            have = READOUTS if ckpt.model.config.aux_dim else READOUTS[:1]
            raise InputError(f"unknown read-out {readout!r} (this checkpoint has: {', '.join(have)})",
                             file=f"model:{path}", field="readout")
        ego = bool((ckpt.meta.get("objects") or {}).get("ego"))
        anticipator = cls(ckpt.model, encoder, ckpt.fps, f"model:{path}", objects, crop_encoder, point, ego, readout,
                          state_estimator)
        if threshold is not None:
            anticipator.threshold = threshold
        return anticipator

    def compute_info(self) -> dict[str, object]:
        return {} if self.encoder is None else self.encoder.info()

    @property
    def last_similarities(self) -> np.ndarray | None:
        """The text branch's C similarities of the last frame (computed when asked: warnings do not read them)."""
        try:
            return self.model.last_similarities().numpy()
        except ValueError:  # nothing streamed since reset
            return None

    def reset(self, episode: EpisodeInfo) -> None:
        self.model.reset()
        if self.objects is not None:
            self.detector = Detector(episode)
            self.sensor = ObjectSensor(episode) if self.objects == "sensor" else None
            # box motion per second at the rate the model steps (a decimated run steps every few decision steps)
            self.tracks = BoxTracks(self.detector.width, self.detector.height, self.fps or episode.fps)

    def step(self, frame: np.ndarray | None, truth: StepTruth) -> float:
        if frame is None and self.needs_frames:
            raise InputError("needs a rendered frame every step", field=self.name)
        feature = None if self.encoder is None else self.encoder.encode(frame)[0]  # type: ignore[arg-type]  # needs_frames
        return self._step_encoded(feature, None if self.objects is None else self._slots(frame, truth))

    def fork(self) -> "LearnedAnticipator":
        """A copy for another episode in the same batch: its own temporal model (the stream state lives in the
        model; the weights are small) and detector state, the frame and crop encoders shared (stateless)."""
        twin = copy.copy(self)
        twin.model = copy.deepcopy(self.model)
        return twin

    def step_batch(self, forks, frames, truths) -> list[float]:
        """The forks' frames through the frame encoder in one batch, every fork's object crops through the crop
        encoder in one batch, then each fork's object slots and temporal model step (the step's state is per
        episode)."""
        if self.needs_frames and any(f is None for f in frames):
            raise InputError("needs a rendered frame every step", field=self.name)
        if self.encoder is None:
            features: list[np.ndarray | None] = [None] * len(forks)
        else:
            features = list(self.encoder.encode(np.stack(frames)))
        if self.objects is None:
            return [a._step_encoded(x, None) for a, x in zip(forks, features)]
        seen = [a._detect(t) for a, t in zip(forks, truths)]
        if self.crop_encoder is None:
            appearance: list[np.ndarray | None] = [None] * len(forks)
        else:
            crops = [_crops(f, s) for f, s in zip(frames, seen)]
            codes = self.crop_encoder.encode(np.concatenate(crops))
            appearance = list(np.split(codes, np.cumsum([len(c) for c in crops])[:-1]))
        return [a._step_encoded(x, a._rows(s, p, t)) for a, x, s, p, t in zip(forks, features, seen, appearance, truths)]

    def _step_encoded(self, feature: np.ndarray | None, slots: np.ndarray | None) -> float:
        """One step from this frame's encoded feature and object slots (None where the model has none)."""
        prob = self.model.step_probability(None if feature is None else torch.from_numpy(feature),
                                           None if slots is None else torch.from_numpy(slots))
        return prob if self.readout == READOUTS[0] else self.model.readout_probability(self.readout)

    def _slots(self, frame: np.ndarray | None, truth: StepTruth) -> np.ndarray:
        """This frame's filled object slots (at least one row; K × object_dim), as :mod:`model.objects` builds them
        for training. Empty slots change nothing in the model's pooling, so they are not fed to it."""
        seen = self._detect(truth)
        appearance = None
        if self.crop_encoder is not None:
            appearance = self.crop_encoder.encode(_crops(frame, seen))  # type: ignore[arg-type]  # needs_frames
        return self._rows(seen, appearance, truth)

    def _detect(self, truth: StepTruth) -> tuple[tuple, np.ndarray, np.ndarray]:
        """This frame's detections, their ``det`` rows and their box geometry (the track history advances)."""
        dets = self.detector.detect(truth)
        det = det_array(dets)
        return dets, det, self.tracks.update(det, track_array(dets))

    def _rows(self, seen: tuple[tuple, np.ndarray, np.ndarray], appearance: np.ndarray | None,
              truth: StepTruth) -> np.ndarray:
        """The filled slots from :meth:`_detect`'s output and the crop encoder's features of those detections."""
        dets, det, geometry = seen
        filled = max(1, len(dets))
        ego = np.array((truth.ego.speed_ms, truth.ego.accel_ms2))
        if self.sensor is not None:
            rows = sensor_features(pad_slots(self.sensor.measure(truth, dets), len(STATE_FIELDS)), det)[:filled]
        else:
            rows = object_features(geometry, pad_slots(appearance, self.crop_encoder.dim))[:filled]  # type: ignore[arg-type]  # pixel kinds have both
            if self.state_estimator is not None:
                rows = self.state_estimator.slots(rows, ego)
        return with_ego(rows, ego) if self.ego else rows


def _crops(frame: np.ndarray, seen: tuple[tuple, np.ndarray, np.ndarray]) -> np.ndarray:
    """The crops of :meth:`LearnedAnticipator._detect`'s detections, cut from ``frame``."""
    dets, det, _ = seen
    return crop_objects(frame, det[: len(dets), :4])


def _encoder_part(ckpt: Checkpoint, path: str | Path, prefix: str, what: str) -> dict[str, torch.Tensor]:
    """The ``encoder.<prefix>.*`` tensors of a checkpoint (one shipped encoder), or one InputError naming them."""
    state = {k[len(prefix) + 1:]: v for k, v in ckpt.encoder_state.items() if k.startswith(prefix + ".")}
    if not state:
        raise InputError(f"{ckpt.meta['objects']['kind']} object checkpoint without its {what} "
                         f"(encoder.{prefix}.* tensors)", file=str(path), field="checkpoint")
    return state


def _frame_encoder(ckpt: Checkpoint, path: str | Path, vgg16_weights: str) -> FrameEncoder:
    name = ckpt.encoder
    if name is None:
        raise InputError("checkpoint was trained on features of an unknown encoder; it cannot run on frames",
                         file=str(path), field="encoder")
    if name == "simcnn":
        state = {k: v for k, v in ckpt.encoder_state.items() if not k.startswith(("crop.", "state."))}
        encoder: FrameEncoder = SimCNNEncoder(state_dict=state or None)
    else:
        encoder = get_frame_encoder(name, vgg16_weights or None)
    if encoder.dim != ckpt.model.config.input_dim:
        raise InputError(f"{name} gives {encoder.dim}-d features but the model expects "
                         f"{ckpt.model.config.input_dim}-d", file=str(path), field="encoder")
    return encoder
