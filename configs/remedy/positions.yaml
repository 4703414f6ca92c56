# An FK position term beside the 6D loss (issue 22 §4: the wrists miss the hand trackers by
# 10-20 cm on new motion although the trackers give their positions). The predicted x0 is
# posed through the crop's skeleton, head on the true head as evaluation places it, and
#   + weight x its MPJPE (m) + hand_weight x its Hand PE (m)
# joins each network's loss (HAD's two HANs, AGRoL, AGRoL-MLP; AvatarPoser's recipe has its
# own FK term). 10 x metres: on the shipped HAD's training crops the terms are ~0.23 and ~0.5
# beside a 6D loss of ~0.43 (models/losses.py PositionLossConfig). Not in the paper.
#   python -m had_lightning fit -c configs/remedy/positions.yaml [experiment=agrol] ...
train:
  position_loss:
    weight: 10.0
    hand_weight: 10.0
