name: agrol
method: agrol
run_dir: pretrained/agrol
data:
  sources:
  - ${mocap:}
  cache_dir: cache/cmu_bandai2
  split: configs/data/splits/cmu_bandai2.yaml
  smplh_model: null
  fps: null
  unit: auto
  mappings: []
  skeleton: canonical
  window: 196
  batch_size: 64
  samples_per_epoch: 4096
  num_workers: 0
  short_takes: pad
  balance_sources: false
  augment:
    mirror: 0.0
    yaw: false
    scale: 0.0
    time_warp: 0.0
    tracker_noise_m: 0.0
    tracker_noise_deg: 0.0
  auto_prepare: true
han:
  motion_dim: 132
  sparse_dim: 54
  frames: 196
  latent_dim: 192
  ife: true
  tfp: true
  hmr: true
  head: sp
  ife_blocks: 2
  tfp_scales:
  - 2
  - 4
  - 8
  hmr_dim: 96
  hmr_residual: true
  hmr_partition: torso_arms_legs
  tfp_upsample: interp_mlp
  time_mlp: false
agrol:
  motion_dim: 132
  sparse_dim: 54
  frames: 196
  latent_dim: 256
  num_blocks: 6
  time_mlp: false
avatarposer:
  sparse_dim: 54
  motion_dim: 132
  embed_dim: 256
  num_layers: 3
  num_heads: 8
  ffn_dim: 2048
  dropout: 0.1
  window: 40
  head_hidden: 256
  train_frames: 4
schedule:
  kind: cosine
  steps: 1000
sampler:
  steps: 8
  pmr_share: 0.25
  phases: had
  kind: ancestral
  eta: 0.0
  noise_scale: 1.0
  samples: 1
train:
  optim:
    optimizer: adamw
    lr: 0.0003
    weight_decay: 0.0001
    decay_every: 225000
    decay_factor: 0.0333333
    grad_clip: 0.0
    warmup_steps: 0
    cooldown_steps: 0
    clip_per_network: true
  intermediate_supervision: true
  loss: per_joint_l2
  position_loss:
    weight: 0.0
    hand_weight: 10.0
  max_epochs: 32
  max_steps: -1
  precision: bf16-mixed
  seed: 0
  compile: true
  checkpoint_every_n_steps: 0
  keep_every_n_steps: 512
  branch_from: null
  on_nonfinite: stop
eval:
  every_n_epochs: 32
  batch_windows: 64
  seed: 1234
  max_sequences: 30
  arm_ik: false
trainer:
  accelerator: cpu
  devices: auto
  strategy: auto
  num_nodes: 1
  log_every_n_steps: 10
  enable_progress_bar: false
  deterministic: false
logger:
  kinds:
  - csv
  wandb_project: had_lightning
  wandb_mode: offline
