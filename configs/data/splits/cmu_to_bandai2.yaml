# Cross-dataset (Table 5): train and validate on CMU, test on bandai2's test takes.
# Written by make_cmu_bandai2.py (run it again to rebuild); take ids as `data prepare` makes
# them from the mocap root (../shared/data/mocap): cmu/... and bandai2/data/<clip>.
#
# CMU: the sides of bundled.yaml (salsa partners together, AMASS protocol-1 sides kept,
# duplicates and broken takes excluded), so CMU test numbers compare with the old ones.
# bandai2 (Bandai-Namco-Research-Motiondataset-2, CC BY-NC 4.0, non-commercial): no actor
# id in the names, so each content x style group (10 contents x 7 styles) is split by clip
# id: the last ids holding ~10 % of the group's frames are test, the ids before them
# holding the next ~10 % are val, the rest train. Blocks of consecutive ids keep takes
# recorded one after the other (near-copies) on one side, and every content and style is
# in every side.
# Here: CMU's train and val takes as above (its test takes unused); bandai2's test takes
# only (its train and val takes unused).
default: none
folders:
  train:
  - cmu
val:
- cmu/bvh/daz/salsa/03
- cmu/bvh/daz/salsa/18
- cmu/bvh/daz/indian/15
- cmu/bvh/daz/martial/07
- cmu/bvh/daz/martial/09
- cmu/asfamc/01/01_12
- cmu/asfamc/01/01_13
test:
- bandai2/data/dataset-2_raise-up-both-hands_active_093
- bandai2/data/dataset-2_raise-up-both-hands_active_094
- bandai2/data/dataset-2_raise-up-both-hands_active_095
- bandai2/data/dataset-2_raise-up-both-hands_active_096
- bandai2/data/dataset-2_raise-up-both-hands_active_097
- bandai2/data/dataset-2_raise-up-both-hands_active_098
- bandai2/data/dataset-2_raise-up-both-hands_active_099
- bandai2/data/dataset-2_raise-up-both-hands_active_100
- bandai2/data/dataset-2_raise-up-both-hands_active_101
- bandai2/data/dataset-2_raise-up-both-hands_active_102
- bandai2/data/dataset-2_raise-up-both-hands_elderly_036
- bandai2/data/dataset-2_raise-up-both-hands_elderly_037
- bandai2/data/dataset-2_raise-up-both-hands_elderly_038
- bandai2/data/dataset-2_raise-up-both-hands_elderly_039
- bandai2/data/dataset-2_raise-up-both-hands_exhausted_037
- bandai2/data/dataset-2_raise-up-both-hands_exhausted_038
- bandai2/data/dataset-2_raise-up-both-hands_exhausted_039
- bandai2/data/dataset-2_raise-up-both-hands_exhausted_040
- bandai2/data/dataset-2_raise-up-both-hands_feminine_056
- bandai2/data/dataset-2_raise-up-both-hands_feminine_057
- bandai2/data/dataset-2_raise-up-both-hands_feminine_058
- bandai2/data/dataset-2_raise-up-both-hands_feminine_059
- bandai2/data/dataset-2_raise-up-both-hands_feminine_060
- bandai2/data/dataset-2_raise-up-both-hands_masculine_053
- bandai2/data/dataset-2_raise-up-both-hands_masculine_054
- bandai2/data/dataset-2_raise-up-both-hands_masculine_055
- bandai2/data/dataset-2_raise-up-both-hands_masculine_056
- bandai2/data/dataset-2_raise-up-both-hands_masculine_057
- bandai2/data/dataset-2_raise-up-both-hands_masculine_058
- bandai2/data/dataset-2_raise-up-both-hands_normal_069
- bandai2/data/dataset-2_raise-up-both-hands_normal_070
- bandai2/data/dataset-2_raise-up-both-hands_normal_071
- bandai2/data/dataset-2_raise-up-both-hands_normal_072
- bandai2/data/dataset-2_raise-up-both-hands_normal_073
- bandai2/data/dataset-2_raise-up-both-hands_normal_074
- bandai2/data/dataset-2_raise-up-both-hands_youthful_057
- bandai2/data/dataset-2_raise-up-both-hands_youthful_058
- bandai2/data/dataset-2_raise-up-both-hands_youthful_059
- bandai2/data/dataset-2_raise-up-both-hands_youthful_060
- bandai2/data/dataset-2_raise-up-both-hands_youthful_061
- bandai2/data/dataset-2_raise-up-left-hand_active_095
- bandai2/data/dataset-2_raise-up-left-hand_active_096
- bandai2/data/dataset-2_raise-up-left-hand_active_097
- bandai2/data/dataset-2_raise-up-left-hand_active_098
- bandai2/data/dataset-2_raise-up-left-hand_active_099
- bandai2/data/dataset-2_raise-up-left-hand_active_100
- bandai2/data/dataset-2_raise-up-left-hand_active_101
- bandai2/data/dataset-2_raise-up-left-hand_active_102
- bandai2/data/dataset-2_raise-up-left-hand_active_103
- bandai2/data/dataset-2_raise-up-left-hand_active_104
- bandai2/data/dataset-2_raise-up-left-hand_elderly_039
- bandai2/data/dataset-2_raise-up-left-hand_elderly_040
- bandai2/data/dataset-2_raise-up-left-hand_elderly_041
- bandai2/data/dataset-2_raise-up-left-hand_elderly_042
- bandai2/data/dataset-2_raise-up-left-hand_exhausted_038
- bandai2/data/dataset-2_raise-up-left-hand_exhausted_039
- bandai2/data/dataset-2_raise-up-left-hand_exhausted_040
- bandai2/data/dataset-2_raise-up-left-hand_exhausted_041
- bandai2/data/dataset-2_raise-up-left-hand_feminine_061
- bandai2/data/dataset-2_raise-up-left-hand_feminine_062
- bandai2/data/dataset-2_raise-up-left-hand_feminine_063
- bandai2/data/dataset-2_raise-up-left-hand_feminine_064
- bandai2/data/dataset-2_raise-up-left-hand_feminine_065
- bandai2/data/dataset-2_raise-up-left-hand_masculine_050
- bandai2/data/dataset-2_raise-up-left-hand_masculine_051
- bandai2/data/dataset-2_raise-up-left-hand_masculine_052
- bandai2/data/dataset-2_raise-up-left-hand_masculine_053
- bandai2/data/dataset-2_raise-up-left-hand_masculine_054
- bandai2/data/dataset-2_raise-up-left-hand_normal_070
- bandai2/data/dataset-2_raise-up-left-hand_normal_071
- bandai2/data/dataset-2_raise-up-left-hand_normal_072
- bandai2/data/dataset-2_raise-up-left-hand_normal_073
- bandai2/data/dataset-2_raise-up-left-hand_normal_074
- bandai2/data/dataset-2_raise-up-left-hand_normal_075
- bandai2/data/dataset-2_raise-up-left-hand_normal_076
- bandai2/data/dataset-2_raise-up-left-hand_youthful_058
- bandai2/data/dataset-2_raise-up-left-hand_youthful_059
- bandai2/data/dataset-2_raise-up-left-hand_youthful_060
- bandai2/data/dataset-2_raise-up-left-hand_youthful_061
- bandai2/data/dataset-2_raise-up-left-hand_youthful_062
- bandai2/data/dataset-2_raise-up-right-hand_active_091
- bandai2/data/dataset-2_raise-up-right-hand_active_092
- bandai2/data/dataset-2_raise-up-right-hand_active_093
- bandai2/data/dataset-2_raise-up-right-hand_active_094
- bandai2/data/dataset-2_raise-up-right-hand_active_095
- bandai2/data/dataset-2_raise-up-right-hand_active_096
- bandai2/data/dataset-2_raise-up-right-hand_active_097
- bandai2/data/dataset-2_raise-up-right-hand_active_098
- bandai2/data/dataset-2_raise-up-right-hand_active_099
- bandai2/data/dataset-2_raise-up-right-hand_active_100
- bandai2/data/dataset-2_raise-up-right-hand_elderly_039
- bandai2/data/dataset-2_raise-up-right-hand_elderly_040
- bandai2/data/dataset-2_raise-up-right-hand_elderly_041
- bandai2/data/dataset-2_raise-up-right-hand_elderly_042
- bandai2/data/dataset-2_raise-up-right-hand_exhausted_037
- bandai2/data/dataset-2_raise-up-right-hand_exhausted_038
- bandai2/data/dataset-2_raise-up-right-hand_exhausted_039
- bandai2/data/dataset-2_raise-up-right-hand_exhausted_040
- bandai2/data/dataset-2_raise-up-right-hand_feminine_060
- bandai2/data/dataset-2_raise-up-right-hand_feminine_061
- bandai2/data/dataset-2_raise-up-right-hand_feminine_062
- bandai2/data/dataset-2_raise-up-right-hand_feminine_063
- bandai2/data/dataset-2_raise-up-right-hand_feminine_064
- bandai2/data/dataset-2_raise-up-right-hand_feminine_065
- bandai2/data/dataset-2_raise-up-right-hand_masculine_047
- bandai2/data/dataset-2_raise-up-right-hand_masculine_048
- bandai2/data/dataset-2_raise-up-right-hand_masculine_049
- bandai2/data/dataset-2_raise-up-right-hand_masculine_050
- bandai2/data/dataset-2_raise-up-right-hand_masculine_051
- bandai2/data/dataset-2_raise-up-right-hand_normal_073
- bandai2/data/dataset-2_raise-up-right-hand_normal_074
- bandai2/data/dataset-2_raise-up-right-hand_normal_075
- bandai2/data/dataset-2_raise-up-right-hand_normal_076
- bandai2/data/dataset-2_raise-up-right-hand_normal_077
- bandai2/data/dataset-2_raise-up-right-hand_normal_078
- bandai2/data/dataset-2_raise-up-right-hand_normal_079
- bandai2/data/dataset-2_raise-up-right-hand_youthful_056
- bandai2/data/dataset-2_raise-up-right-hand_youthful_057
- bandai2/data/dataset-2_raise-up-right-hand_youthful_058
- bandai2/data/dataset-2_raise-up-right-hand_youthful_059
- bandai2/data/dataset-2_raise-up-right-hand_youthful_060
- bandai2/data/dataset-2_run_active_054
- bandai2/data/dataset-2_run_active_055
- bandai2/data/dataset-2_run_active_056
- bandai2/data/dataset-2_run_active_057
- bandai2/data/dataset-2_run_active_058
- bandai2/data/dataset-2_run_active_059
- bandai2/data/dataset-2_run_elderly_026
- bandai2/data/dataset-2_run_elderly_027
- bandai2/data/dataset-2_run_elderly_028
- bandai2/data/dataset-2_run_exhausted_038
- bandai2/data/dataset-2_run_exhausted_039
- bandai2/data/dataset-2_run_exhausted_040
- bandai2/data/dataset-2_run_exhausted_041
- bandai2/data/dataset-2_run_feminine_042
- bandai2/data/dataset-2_run_feminine_043
- bandai2/data/dataset-2_run_feminine_044
- bandai2/data/dataset-2_run_feminine_045
- bandai2/data/dataset-2_run_masculine_043
- bandai2/data/dataset-2_run_masculine_044
- bandai2/data/dataset-2_run_masculine_045
- bandai2/data/dataset-2_run_masculine_046
- bandai2/data/dataset-2_run_masculine_047
- bandai2/data/dataset-2_run_normal_048
- bandai2/data/dataset-2_run_normal_049
- bandai2/data/dataset-2_run_normal_050
- bandai2/data/dataset-2_run_normal_051
- bandai2/data/dataset-2_run_normal_052
- bandai2/data/dataset-2_run_youthful_042
- bandai2/data/dataset-2_run_youthful_043
- bandai2/data/dataset-2_run_youthful_044
- bandai2/data/dataset-2_run_youthful_045
- bandai2/data/dataset-2_walk-turn-left_active_037
- bandai2/data/dataset-2_walk-turn-left_active_038
- bandai2/data/dataset-2_walk-turn-left_active_039
- bandai2/data/dataset-2_walk-turn-left_active_040
- bandai2/data/dataset-2_walk-turn-left_active_041
- bandai2/data/dataset-2_walk-turn-left_elderly_029
- bandai2/data/dataset-2_walk-turn-left_elderly_030
- bandai2/data/dataset-2_walk-turn-left_elderly_031
- bandai2/data/dataset-2_walk-turn-left_exhausted_035
- bandai2/data/dataset-2_walk-turn-left_exhausted_036
- bandai2/data/dataset-2_walk-turn-left_exhausted_037
- bandai2/data/dataset-2_walk-turn-left_exhausted_038
- bandai2/data/dataset-2_walk-turn-left_exhausted_039
- bandai2/data/dataset-2_walk-turn-left_feminine_029
- bandai2/data/dataset-2_walk-turn-left_feminine_030
- bandai2/data/dataset-2_walk-turn-left_feminine_031
- bandai2/data/dataset-2_walk-turn-left_masculine_028
- bandai2/data/dataset-2_walk-turn-left_masculine_029
- bandai2/data/dataset-2_walk-turn-left_masculine_030
- bandai2/data/dataset-2_walk-turn-left_normal_031
- bandai2/data/dataset-2_walk-turn-left_normal_032
- bandai2/data/dataset-2_walk-turn-left_normal_033
- bandai2/data/dataset-2_walk-turn-left_normal_034
- bandai2/data/dataset-2_walk-turn-left_youthful_028
- bandai2/data/dataset-2_walk-turn-left_youthful_029
- bandai2/data/dataset-2_walk-turn-left_youthful_030
- bandai2/data/dataset-2_walk-turn-right_active_038
- bandai2/data/dataset-2_walk-turn-right_active_039
- bandai2/data/dataset-2_walk-turn-right_active_040
- bandai2/data/dataset-2_walk-turn-right_active_041
- bandai2/data/dataset-2_walk-turn-right_elderly_028
- bandai2/data/dataset-2_walk-turn-right_elderly_029
- bandai2/data/dataset-2_walk-turn-right_elderly_030
- bandai2/data/dataset-2_walk-turn-right_exhausted_034
- bandai2/data/dataset-2_walk-turn-right_exhausted_035
- bandai2/data/dataset-2_walk-turn-right_exhausted_036
- bandai2/data/dataset-2_walk-turn-right_exhausted_037
- bandai2/data/dataset-2_walk-turn-right_feminine_029
- bandai2/data/dataset-2_walk-turn-right_feminine_030
- bandai2/data/dataset-2_walk-turn-right_feminine_031
- bandai2/data/dataset-2_walk-turn-right_masculine_028
- bandai2/data/dataset-2_walk-turn-right_masculine_029
- bandai2/data/dataset-2_walk-turn-right_masculine_030
- bandai2/data/dataset-2_walk-turn-right_normal_032
- bandai2/data/dataset-2_walk-turn-right_normal_033
- bandai2/data/dataset-2_walk-turn-right_normal_034
- bandai2/data/dataset-2_walk-turn-right_normal_035
- bandai2/data/dataset-2_walk-turn-right_youthful_028
- bandai2/data/dataset-2_walk-turn-right_youthful_029
- bandai2/data/dataset-2_walk-turn-right_youthful_030
- bandai2/data/dataset-2_walk_active_030
- bandai2/data/dataset-2_walk_active_031
- bandai2/data/dataset-2_walk_active_032
- bandai2/data/dataset-2_walk_elderly_016
- bandai2/data/dataset-2_walk_elderly_017
- bandai2/data/dataset-2_walk_exhausted_021
- bandai2/data/dataset-2_walk_exhausted_022
- bandai2/data/dataset-2_walk_exhausted_023
- bandai2/data/dataset-2_walk_feminine_025
- bandai2/data/dataset-2_walk_feminine_026
- bandai2/data/dataset-2_walk_feminine_027
- bandai2/data/dataset-2_walk_masculine_024
- bandai2/data/dataset-2_walk_masculine_025
- bandai2/data/dataset-2_walk_normal_023
- bandai2/data/dataset-2_walk_normal_024
- bandai2/data/dataset-2_walk_youthful_025
- bandai2/data/dataset-2_walk_youthful_026
- bandai2/data/dataset-2_walk_youthful_027
- bandai2/data/dataset-2_wave-both-hands_active_032
- bandai2/data/dataset-2_wave-both-hands_active_033
- bandai2/data/dataset-2_wave-both-hands_active_034
- bandai2/data/dataset-2_wave-both-hands_active_035
- bandai2/data/dataset-2_wave-both-hands_elderly_027
- bandai2/data/dataset-2_wave-both-hands_elderly_028
- bandai2/data/dataset-2_wave-both-hands_elderly_029
- bandai2/data/dataset-2_wave-both-hands_exhausted_029
- bandai2/data/dataset-2_wave-both-hands_exhausted_030
- bandai2/data/dataset-2_wave-both-hands_exhausted_031
- bandai2/data/dataset-2_wave-both-hands_feminine_025
- bandai2/data/dataset-2_wave-both-hands_feminine_026
- bandai2/data/dataset-2_wave-both-hands_feminine_027
- bandai2/data/dataset-2_wave-both-hands_masculine_026
- bandai2/data/dataset-2_wave-both-hands_masculine_027
- bandai2/data/dataset-2_wave-both-hands_masculine_028
- bandai2/data/dataset-2_wave-both-hands_normal_028
- bandai2/data/dataset-2_wave-both-hands_normal_029
- bandai2/data/dataset-2_wave-both-hands_normal_030
- bandai2/data/dataset-2_wave-both-hands_youthful_026
- bandai2/data/dataset-2_wave-both-hands_youthful_027
- bandai2/data/dataset-2_wave-both-hands_youthful_028
- bandai2/data/dataset-2_wave-left-hand_active_033
- bandai2/data/dataset-2_wave-left-hand_active_034
- bandai2/data/dataset-2_wave-left-hand_active_035
- bandai2/data/dataset-2_wave-left-hand_active_036
- bandai2/data/dataset-2_wave-left-hand_elderly_026
- bandai2/data/dataset-2_wave-left-hand_elderly_027
- bandai2/data/dataset-2_wave-left-hand_elderly_028
- bandai2/data/dataset-2_wave-left-hand_exhausted_028
- bandai2/data/dataset-2_wave-left-hand_exhausted_029
- bandai2/data/dataset-2_wave-left-hand_exhausted_030
- bandai2/data/dataset-2_wave-left-hand_feminine_025
- bandai2/data/dataset-2_wave-left-hand_feminine_026
- bandai2/data/dataset-2_wave-left-hand_feminine_027
- bandai2/data/dataset-2_wave-left-hand_masculine_026
- bandai2/data/dataset-2_wave-left-hand_masculine_027
- bandai2/data/dataset-2_wave-left-hand_masculine_028
- bandai2/data/dataset-2_wave-left-hand_normal_029
- bandai2/data/dataset-2_wave-left-hand_normal_030
- bandai2/data/dataset-2_wave-left-hand_normal_031
- bandai2/data/dataset-2_wave-left-hand_youthful_027
- bandai2/data/dataset-2_wave-left-hand_youthful_028
- bandai2/data/dataset-2_wave-left-hand_youthful_029
- bandai2/data/dataset-2_wave-right-hand_active_031
- bandai2/data/dataset-2_wave-right-hand_active_032
- bandai2/data/dataset-2_wave-right-hand_active_033
- bandai2/data/dataset-2_wave-right-hand_active_034
- bandai2/data/dataset-2_wave-right-hand_elderly_026
- bandai2/data/dataset-2_wave-right-hand_elderly_027
- bandai2/data/dataset-2_wave-right-hand_elderly_028
- bandai2/data/dataset-2_wave-right-hand_exhausted_029
- bandai2/data/dataset-2_wave-right-hand_exhausted_030
- bandai2/data/dataset-2_wave-right-hand_exhausted_031
- bandai2/data/dataset-2_wave-right-hand_feminine_026
- bandai2/data/dataset-2_wave-right-hand_feminine_027
- bandai2/data/dataset-2_wave-right-hand_feminine_028
- bandai2/data/dataset-2_wave-right-hand_masculine_026
- bandai2/data/dataset-2_wave-right-hand_masculine_027
- bandai2/data/dataset-2_wave-right-hand_masculine_028
- bandai2/data/dataset-2_wave-right-hand_normal_028
- bandai2/data/dataset-2_wave-right-hand_normal_029
- bandai2/data/dataset-2_wave-right-hand_normal_030
- bandai2/data/dataset-2_wave-right-hand_youthful_027
- bandai2/data/dataset-2_wave-right-hand_youthful_028
- bandai2/data/dataset-2_wave-right-hand_youthful_029
exclude:
  cmu/bvh/mb/01_01: the same take as cmu/asfamc/01/01_01 (kept as a cross-check of the two readers)
  cmu/bvh/mb/02_01: the same take as cmu/asfamc/02/02_01
  cmu/bvh/mb/05_06: its right hip twist flips by ~180 deg between frames (99th-percentile jump 108 deg/frame), a conversion
    artefact
  cmu/bvh/daz/standard: the Daz skeleton alone, 3 frames of rest pose
  cmu/asfamc/01/01_02: 'a CMU test take: this split tests on bandai2'
  cmu/asfamc/01/01_14: 'a CMU test take: this split tests on bandai2'
  cmu/bvh/daz/salsa/05: 'a CMU test take: this split tests on bandai2'
  cmu/bvh/daz/salsa/20: 'a CMU test take: this split tests on bandai2'
  cmu/bvh/daz/salsa/10: 'a CMU test take: this split tests on bandai2'
  cmu/bvh/daz/salsa/25: 'a CMU test take: this split tests on bandai2'
  cmu/bvh/daz/indian/13: 'a CMU test take: this split tests on bandai2'
  cmu/bvh/daz/martial/04: 'a CMU test take: this split tests on bandai2'
