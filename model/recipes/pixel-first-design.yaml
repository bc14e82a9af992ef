# The pixel model's first design, shipped in model/checkpoints/default/ until the third design (default.yaml)
# replaced it; kept to rebuild it (`make model` does not). Its pipeline:
#   clips (baseline rollouts of scenarios/train/ and the held-out scenarios/test/, with the detector sensor model's
#   boxes, crops and the object-list sensor's readings) → simcnn pretrained on per-frame ground truth → crop encoder
#   pretrained on per-object lamps → frozen frame + object features → Dual-Branch training (frame features, object
#   slots pooled by attention, MiniLM text branch, auxiliary look-ahead heads) → test metrics → the operating point
#   chosen closed-loop on scenarios/val/.
# The checkpoint's metadata records this recipe's SHA-256 (of its validated content; comments do not count) and the
# data config's. Work files (clips, features, the raw checkpoint) go to data.root, which git ignores.
# Its training split names the five training suites it was built from (scenarios/train/ has since gained
# near-miss.yaml), and its clips have their own work folder, since later recipes cut their clips differently.
# Reproduce: testbed build-model --recipe model/recipes/pixel-first-design.yaml --workers 2
format: testbed-recipe/1
name: pixel-first-design
description: Object-level Dual-Branch (detector boxes + crops + frame features), text branch on MiniLM.
inputs: pixel
data:
  root: out/recipe-data-pixel
  clips: {fps: 20, frames: 100, align: dad, size: 112}
  splits:
    train:
      suites: [scenarios/train/ccr.yaml, scenarios/train/ccrb.yaml, scenarios/train/crossing.yaml,
               scenarios/train/cut.yaml, scenarios/train/lookalike.yaml]
      episodes: 900
      seed: 0
    test: {suites: [scenarios/test/], episodes: 300, seed: 500000}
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
select:
  suites: [scenarios/val/]
  thresholds: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 0.98]
  debounce: [[1, 1], [2, 3], [3, 5]]
  hold_s: [0.0, 1.0]
  max_false_warnings: 1
out: out/pixel-first-design
threads: 2
