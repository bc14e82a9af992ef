# The recipe of the model shipped in model/checkpoints/default/ — `make model` runs it:
#   clips (baseline rollouts of scenarios/train/ and the held-out scenarios/test/) → simcnn pretrained on per-frame
#   ground truth → frozen features → Dual-Branch training (simcnn features + MiniLM text branch) → test metrics.
# The checkpoint's metadata records this recipe's SHA-256 (of its validated content; comments do not count) and the
# data config's. Work files (clips, features, the raw checkpoint) go to data.root, which git ignores.
format: testbed-recipe/1
name: default
description: Dual-Branch on pretrained simcnn features of simulator clips, text branch on MiniLM.
data:
  root: out/recipe-default
  clips: {fps: 20, frames: 100, align: dad, size: 112}
  splits:
    train: {suites: [scenarios/train/], episodes: 900, seed: 0}
    test: {suites: [scenarios/test/], episodes: 300, seed: 500000}
pretrain:
  frames_per_clip: 16
  epochs: 8
  batch_size: 64
  lr: 0.002
  seed: 0
train:
  text_encoder: minilm
  epochs: 24
  batch_size: 10
  lr: 0.001
  threshold_lr: 0.1
  weight_decay: 0.0001
  val_fraction: 0.1
  seed: 0
  hidden_dim: 256
  num_heads: 8
  window: 50
out: model/checkpoints/default
threads: 2
