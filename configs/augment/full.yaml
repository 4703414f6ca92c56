# Every training-crop augmentation of data/augment.py at once (issue 22 §3), for any method:
#   python -m had_lightning fit -c configs/augment/full.yaml [experiment=agrol] ...
# A data-side remedy: every method trained with it sees the same transformed crops.
data:
  augment:
    mirror: 0.5            # left/right mirror, half the crops
    yaw: true              # any facing direction
    scale: 0.1             # bodies 0.9-1.1x the canonical one
    time_warp: 0.2         # 0.8-1.2x speed
    tracker_noise_m: 0.003 # 3 mm tracker position jitter
    tracker_noise_deg: 1.0 # 1 degree tracker orientation jitter
