# The pixel model's recipe (default.yaml) trained also on the collision boundary of cut-in and CCRb
# (scenarios/train-boundary/: draws across the boundary labelled by outcome; 1480 clips, so that every other
# (suite, family) group keeps its 87). Built once (bench/RESULTS-notes.md, "Eleventh round"): on scenarios/val/, under
# the shipped selection rule, it avoids 32 of 63 crashes at 4 of 249 false warnings, where the shipped weights avoid
# 40 at 4; so it is not shipped. `make model` does not build it.
# Reproduce: testbed build-model --recipe model/recipes/default-boundary.yaml --workers 2
format: testbed-recipe/1
name: default-boundary
description: Pixel Dual-Branch on per-object states estimated from detector boxes and crops, text branch on MiniLM.
inputs: estimated
data:
  root: out/model-data-boundary
  clips: {fps: 20, frames: 100, align: dad, size: 112, negative_after_s: 3.0}
  splits:
    train: {suites: [scenarios/train-boundary/, scenarios/train/], episodes: 1480, seed: 0}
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
out: out/default-boundary
threads: 2
