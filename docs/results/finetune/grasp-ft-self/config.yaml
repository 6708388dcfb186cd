out: runs/grasp-ft-self
data: runs/selftrain/grasps
min_hold_rate: split
resume: false
init_weights: assets/checkpoints/graspnet.safetensors
hand: null
flat_hand_mean: true
trainer:
  batch_size: 32
  lr: 0.0003
  lr_schedule: cosine
  warmup_steps: 100
  min_lr_ratio: 0.05
  kl_factor_start: 1.0
  kl_factor_end: 1.0
  kl_ramp:
  - 0.0
  - 1.0
  weight_decay: 0.0
  epochs: 100000
  max_steps: 1500
  max_minutes: null
  num_points: 1024
  augment:
    enabled: true
    rotation_deg: 180.0
    translation: 0.01
  amp: auto
  device: auto
  threads: 2
  seed: 0
  num_workers: 0
  val_every: 500
  val_max_batches: 20
  checkpoint_every: 500
  checkpoint_minutes: 10.0
  keep_checkpoints: 3
  grad_clip: null
  progress: true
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
  encoder:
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
  hidden_widths:
  - 512
  - 256
  - 256
  - 128
  norm: batch
  vertex_form: l2
  penetration_form: paper
  consistency_vertices: prior
  consistency_reduction: sum
  frame: contact
  weights:
    vertex: 35.0
    transl: 0.1
    pose: 0.1
    penetration: 5.0
    consistency: 0.05
    joint_limit: 0.05
    grip: 0.0
    hand_depth: 1.0
    touch: 0.0
  hypotheses: 1
  wta_relax: 0.05
contact_checkpoint: assets/checkpoints/contact_cvae.safetensors
recon_prob: 0.5
recon_use_mean: false
thin_prob: 0.0
thin_share:
- 0.2
- 1.0
