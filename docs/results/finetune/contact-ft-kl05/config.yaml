out: runs/contact-ft-kl05
data: assets/data/grasps
min_hold_rate: split
resume: false
init_weights: assets/checkpoints/contact_cvae.safetensors
hand: null
flat_hand_mean: true
trainer:
  batch_size: 32
  lr: 0.0003
  lr_schedule: cosine
  warmup_steps: 200
  min_lr_ratio: 0.05
  kl_factor_start: 0.5
  kl_factor_end: 0.5
  kl_ramp:
  - 0.0
  - 1.0
  weight_decay: 0.0
  epochs: 100000
  max_steps: 3000
  max_minutes: null
  num_points: 1024
  augment:
    enabled: true
    rotation_deg: 180.0
    translation: 0.01
  amp: auto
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
  condition_encoder:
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
  posterior_encoder:
    in_channels: 4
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
  decoder_widths:
  - 256
  - 128
  - 64
  decoder_norm: batch
  contact_threshold: 0.4
  dice_form: paper
  weights:
    bce: 0.5
    dice: 0.5
    kl: 0.001
