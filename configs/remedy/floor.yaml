# Every network sees the trackers on the floor around the head, not in the room
# (models/input_frame.py): frame by frame, the head's horizontal position is taken from the
# three trackers' horizontal positions, so a take moved along the floor is the same input.
# A remedy for what `test ... eval.shift_m=3` measures (RESULTS.md "Where in the room": the
# regressors lose 2.7-5.0 cm with the CMU test takes moved 3 m). Not in the paper or the
# baselines' recipes; the evaluation is the protocol's. One switch per network config, so
# the file acts on whichever method is trained:
#   python -m had_lightning fit -c configs/remedy/floor.yaml [experiment=avatarposer] ...
han:
  input_frame: floor
agrol:
  input_frame: floor
avatarposer:
  input_frame: floor
