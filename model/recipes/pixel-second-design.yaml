# The pixel model's second design — the objects reference's (objects.yaml): near-miss training clips, negative clips
# up to 3 s past their critical moment, the ego's speed and acceleration in every object slot, and the warning
# read-out chosen closed-loop with the operating point — on the same clips as objects.yaml. Built once (bench/
# RESULTS-notes.md, "The pixel model's second design"): on scenarios/val/ it avoided 13 of 41 crashes against the
# shipped first design's 17 (both at 1 false warning of 37), so it is not shipped; `make model` does not build it.
# Reproduce: testbed build-model --recipe model/recipes/pixel-second-design.yaml --workers 2
format: testbed-recipe/1
name: pixel-second-design
description: Object-level Dual-Branch (detector boxes + crops + frame features), text branch on MiniLM.
inputs: pixel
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
ego: true
select:
  suites: [scenarios/val/]
  thresholds: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 0.98]
  debounce: [[1, 1], [2, 3], [3, 5]]
  hold_s: [0.0, 1.0]
  max_false_warnings: 1
  readouts: [accident, within_1s, within_2s, within_3s]
out: out/pixel-second-design
threads: 2
