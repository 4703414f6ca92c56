# The augmentations that keep the body and its timing: a left/right mirror and any facing
# direction (issue 22 §3). Against configs/augment/full.yaml it leaves out what changes the
# body (scale: the protocol scores every take on one canonical skeleton), the speed and the
# trackers' noise.
#   python -m had_lightning fit -c configs/augment/geometry.yaml [experiment=agrol] ...
data:
  augment:
    mirror: 0.5
    yaw: true
