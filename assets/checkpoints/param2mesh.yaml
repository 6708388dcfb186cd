out: runs/param2mesh-cpu
data: assets/data/grasps
resume: false
hand: null
flat_hand_mean: true
trainer:
  batch_size: 32
  lr: 0.001
  lr_schedule: cosine
  warmup_steps: 200
  min_lr_ratio: 0.05
  weight_decay: 0.0
  epochs: 100000
  max_steps: 3000
  num_points: 1024
  augment:
    enabled: true
    rotation_deg: 180.0
    translation: 0.01
  amp: bf16
  device: auto
  threads: 1
  seed: 0
  num_workers: 0
  val_every: 500
  val_max_batches: 20
  checkpoint_every: 500
  checkpoint_minutes: 10.0
  keep_checkpoints: 3
  grad_clip: null
  progress: false
synthetic:
  num_train: 64
  num_val: 16
  num_points: 1024
  objects:
  - mug
  - duck
  - bunny
  - cylinder
  seed: 0
model:
  latent_dim: 64
  object_encoder:
    in_channels: 3
    widths:
    - 64
    - 128
    - 128
    - 256
    - 512
    input_transform: false
    feature_transform: false
    tnet_widths:
    - 64
    - 128
    - 1024
    tnet_fc_widths:
    - 512
    - 256
    norm: batch
  hidden: 256
  weights:
    vertex: 35.0
    transl: 0.1
    pose: 0.1
    kl: 0.002
