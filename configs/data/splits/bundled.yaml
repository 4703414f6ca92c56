# The default split of the bundled CMU data (../shared/data/mocap), by take.
# About 80/10/10 of the minutes (`python -m had_lightning data info` prints the figures).
# Rules it keeps:
#  - salsa partners (daz/salsa NN and NN+15 are the two dancers of one trial) share a side;
#  - takes in the AMASS protocol-1 CMU lists keep their side there: 01_02 is a test take,
#    01_01, 01_03, 01_05..01_11, 02_*, 05_06, 11_01, 131_01..03 are training takes;
#  - a take present in two formats is used once: the MotionBuilder BVH copies of 01_01
#    and 02_01 are excluded, the ASF/AMC originals are kept;
#  - a take whose rotations are broken in the file (see the exclusion reasons) is not used.
# Ids are file paths relative to the source folder, without extension.
default: train
val:
  - cmu/bvh/daz/salsa/03
  - cmu/bvh/daz/salsa/18
  - cmu/bvh/daz/indian/15
  - cmu/bvh/daz/martial/07
  - cmu/bvh/daz/martial/09
  - cmu/asfamc/01/01_12
  - cmu/asfamc/01/01_13
test:
  - cmu/asfamc/01/01_02
  - cmu/asfamc/01/01_14
  - cmu/bvh/daz/salsa/05
  - cmu/bvh/daz/salsa/20
  - cmu/bvh/daz/salsa/10
  - cmu/bvh/daz/salsa/25
  - cmu/bvh/daz/indian/13
  - cmu/bvh/daz/martial/04
exclude:
  cmu/bvh/mb/01_01: the same take as cmu/asfamc/01/01_01 (kept as a cross-check of the two readers)
  cmu/bvh/mb/02_01: the same take as cmu/asfamc/02/02_01
  cmu/bvh/mb/05_06: its right hip twist flips by ~180 deg between frames (99th-percentile jump 108 deg/frame), a conversion artefact
  cmu/bvh/daz/standard: the Daz skeleton alone, 3 frames of rest pose
# The mocap root also holds bandai2/data.zip: it is not part of this split (made for the
# CMU data alone; the shipped runs trained on CMU only), so its takes are not read.
folders:
  none: [bandai2]
