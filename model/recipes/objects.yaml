# The recipe of the `objects` reference shipped in model/checkpoints/objects/ — `make model` runs it after
# default.yaml, on the same clips: per detected object (the detector sensor model's boxes) the object-list sensor's
# noisy range, range rate, lateral offset, lateral speed and brake/indicator flags, plus the ego's own speed and
# acceleration — never a TTC reading, never the future — through the same temporal model (which derives each
# object's closing rate over range, lateral offset at contact and required deceleration from those readings itself:
# `kinematics`), losses, text branch and closed-loop choice of the read-out and operating point. It tells how much of the pixel model's gap to a TTC rule is
# perception and how much anticipation. Like the pixel model it ships as an ensemble of three temporal models
# (`train.members: 3`, seeds 0–2; bench/RESULTS-notes.md, "Ninth round"), so the two differ in their inputs alone.
format: testbed-recipe/1
name: objects
description: The perception-free reference — the same temporal model on the object-list sensor's noisy range, range rate, lateral offset, lateral speed and lamp flags per detected object.
inputs: sensor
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
  seed: 0
  crops_per_clip: 48
  crop_epochs: 6
train:
  text_encoder: minilm
  epochs: 24
  batch_size: 10
  lr: 0.001
  threshold_lr: 0.1
  weight_decay: 0.0001
  val_fraction: 0.1
  seed: 0
  hidden_dim: 128
  num_heads: 4
  window: 50
  aux_weight: 1.0
  select_by: tta_at_far
  mirror: true
  kinematics: true
  members: 3
ego: true
select:
  suites: [scenarios/val/]
  thresholds: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 0.98]
  debounce: [[1, 1], [2, 3], [3, 5]]
  hold_s: [0.0, 1.0]
  max_false_warnings: 5  # 2 % of val's 249 safe episodes (near misses of every crash family among them)
  readouts: [accident, within_2s, within_3s]
out: model/checkpoints/objects
threads: 2
