# The wrists' FK position term alone (issue 22 §4): configs/remedy/positions.yaml without its
# all-joint term. The head-aligned wrist depends only on the root, spine, neck, head and arm
# rotations, so the legs stay on the 6D loss alone: with the all-joint term, HAD trained on
# CMU gained 6.6 cm of hand PE on bandai2 but lost 3.0 cm of lower-body PE (RESULTS.md
# "The hands: an FK position term"). Not in the paper. Now the default (PositionLossConfig):
# this file keeps the commands that name it; train.position_loss.hand_weight=0 switches it off.
#   python -m had_lightning fit -c configs/remedy/hands.yaml [experiment=agrol] ...
train:
  position_loss:
    weight: 0.0
    hand_weight: 10.0
