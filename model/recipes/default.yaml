# The recipe of the pixel model shipped in model/checkpoints/default/ (its third design) — `make model` runs it, and
# objects.yaml after it, on the same clips:
#   clips (baseline rollouts of scenarios/train/ and the held-out scenarios/test/ — cars, trucks, motorcycles,
#   pedestrians and bicyclists — with the detector sensor model's boxes, 32² crops and, for training targets only,
#   the exact relative state of every detected object)
#   → crop encoder pretrained on per-object lamps → per-object pixel slots (box geometry over time + crop feature)
#   → the state estimator (model/encoders/state.py), fitted per object and per frame on the exact states: range,
#     lateral offset, their rates and lamp probabilities read off each box and crop, out-of-fold on the training
#     clips, averaged over 3 fits from other seeds (one fit's draw moved the val result by 11 crashes)
#   → the objects reference's temporal model on those estimates (no frame features, so no simcnn is pretrained;
#     MiniLM text branch, auxiliary look-ahead heads; each slot's embedding also reads the estimates' kinematic
#     features — closing rate over range, lateral offset at contact, required deceleration — and trains on mirror
#     images too), trained three times (train.members: the seeds 1, 2, 3 on the same clips and validation split) and
#     shipped as one ensemble whose probabilities are averaged (model/ensemble.py; streamed as one batched step)
#   → test metrics → read-out and operating point chosen closed-loop on scenarios/val/.
# Why: trained end to end on clip labels, the first two designs never learned to read box looming as an inverse time
# to contact and leaned on the frame features instead, which do not carry over to hand-written scenes
# (bench/RESULTS-notes.md, "Third design").
# Seeds: 1 for pretraining and training (seed 0, the same recipe otherwise, chose a point that avoids 35 of val's
# 63 crashes, seed 1 one that avoids 43; bench/RESULTS-notes.md, "Eighth round"). Three members: one draw decided
# too much; the ensemble of seeds 1–3 avoids 46 of 63 on val at its chosen point ("Ninth round").
# The checkpoint's metadata records this recipe's SHA-256 (of its validated content; comments do not count) and the
# data config's. Work files (clips, features, the raw checkpoint) go to data.root, which git ignores.
format: testbed-recipe/1
name: default
description: Pixel Dual-Branch on per-object states estimated from detector boxes and crops, text branch on MiniLM.
inputs: estimated
data:
  root: out/model-data
  clips: {fps: 20, frames: 100, align: dad, size: 112, negative_after_s: 3.0}
  splits:
    train: {suites: [scenarios/train/], episodes: 1300, seed: 0}
    test: {suites: [scenarios/test/], episodes: 360, seed: 500000}
pretrain:
  frames_per_clip: 16
  epochs: 8
  batch_size: 64
  lr: 0.002
  seed: 1
  crops_per_clip: 48
  crop_epochs: 6
  state_epochs: 30
  state_folds: 2
  state_members: 3
train:
  text_encoder: minilm
  epochs: 24
  batch_size: 10
  lr: 0.001
  threshold_lr: 0.1
  weight_decay: 0.0001
  val_fraction: 0.1
  seed: 1
  hidden_dim: 128
  num_heads: 4
  window: 50
  aux_weight: 1.0
  select_by: tta_at_far
  mirror: true
  kinematics: true
  frame_features: false
  members: 3
ego: true
select:
  suites: [scenarios/val/]
  thresholds: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 0.98]
  debounce: [[1, 1], [2, 3], [3, 5]]
  hold_s: [0.0, 1.0]
  max_false_warnings: 5  # 2 % of val's 249 safe episodes (near misses of every crash family among them)
  readouts: [accident, within_2s, within_3s]
out: model/checkpoints/default
threads: 2
