# Each hand turned on its forearm for a whole training crop, by up to 25 degrees about a
# random axis (data/augment.py wrist_bend_deg: the wrists' local rotations, so the hand
# trackers' orientations and the wrists' target rows change together and no joint moves).
# Why: `drift` measures bandai2's hands ~21 deg bent on the forearm against CMU's ~6
# (RESULTS.md "How new is the motion"), so a model trained on one studio reads where the
# elbow is from that studio's hand posture; a controller's grip is any user's. Not in the
# paper or the baselines' recipes; a data-side remedy, so it acts on every method alike:
#   python -m had_lightning fit -c configs/remedy/wrist_bend.yaml [experiment=agrol] ...
data:
  augment:
    wrist_bend_deg: 25.0
