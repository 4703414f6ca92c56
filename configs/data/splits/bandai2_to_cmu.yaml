# Cross-dataset (Table 5): train and validate on bandai2, test on CMU's test takes.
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
# Here: bandai2's train and val takes as above (its test takes unused); CMU's test takes
# only (its other takes unused).
default: none
folders:
  train:
  - bandai2
val:
- bandai2/data/dataset-2_raise-up-both-hands_active_083
- bandai2/data/dataset-2_raise-up-both-hands_active_084
- bandai2/data/dataset-2_raise-up-both-hands_active_085
- bandai2/data/dataset-2_raise-up-both-hands_active_086
- bandai2/data/dataset-2_raise-up-both-hands_active_087
- bandai2/data/dataset-2_raise-up-both-hands_active_088
- bandai2/data/dataset-2_raise-up-both-hands_active_089
- bandai2/data/dataset-2_raise-up-both-hands_active_090
- bandai2/data/dataset-2_raise-up-both-hands_active_091
- bandai2/data/dataset-2_raise-up-both-hands_active_092
- bandai2/data/dataset-2_raise-up-both-hands_elderly_032
- bandai2/data/dataset-2_raise-up-both-hands_elderly_033
- bandai2/data/dataset-2_raise-up-both-hands_elderly_034
- bandai2/data/dataset-2_raise-up-both-hands_elderly_035
- bandai2/data/dataset-2_raise-up-both-hands_exhausted_034
- bandai2/data/dataset-2_raise-up-both-hands_exhausted_035
- bandai2/data/dataset-2_raise-up-both-hands_exhausted_036
- bandai2/data/dataset-2_raise-up-both-hands_feminine_051
- bandai2/data/dataset-2_raise-up-both-hands_feminine_052
- bandai2/data/dataset-2_raise-up-both-hands_feminine_053
- bandai2/data/dataset-2_raise-up-both-hands_feminine_054
- bandai2/data/dataset-2_raise-up-both-hands_feminine_055
- bandai2/data/dataset-2_raise-up-both-hands_masculine_048
- bandai2/data/dataset-2_raise-up-both-hands_masculine_049
- bandai2/data/dataset-2_raise-up-both-hands_masculine_050
- bandai2/data/dataset-2_raise-up-both-hands_masculine_051
- bandai2/data/dataset-2_raise-up-both-hands_masculine_052
- bandai2/data/dataset-2_raise-up-both-hands_normal_063
- bandai2/data/dataset-2_raise-up-both-hands_normal_064
- bandai2/data/dataset-2_raise-up-both-hands_normal_065
- bandai2/data/dataset-2_raise-up-both-hands_normal_066
- bandai2/data/dataset-2_raise-up-both-hands_normal_067
- bandai2/data/dataset-2_raise-up-both-hands_normal_068
- bandai2/data/dataset-2_raise-up-both-hands_youthful_052
- bandai2/data/dataset-2_raise-up-both-hands_youthful_053
- bandai2/data/dataset-2_raise-up-both-hands_youthful_054
- bandai2/data/dataset-2_raise-up-both-hands_youthful_055
- bandai2/data/dataset-2_raise-up-both-hands_youthful_056
- bandai2/data/dataset-2_raise-up-left-hand_active_085
- bandai2/data/dataset-2_raise-up-left-hand_active_086
- bandai2/data/dataset-2_raise-up-left-hand_active_087
- bandai2/data/dataset-2_raise-up-left-hand_active_088
- bandai2/data/dataset-2_raise-up-left-hand_active_089
- bandai2/data/dataset-2_raise-up-left-hand_active_090
- bandai2/data/dataset-2_raise-up-left-hand_active_091
- bandai2/data/dataset-2_raise-up-left-hand_active_092
- bandai2/data/dataset-2_raise-up-left-hand_active_093
- bandai2/data/dataset-2_raise-up-left-hand_active_094
- bandai2/data/dataset-2_raise-up-left-hand_elderly_035
- bandai2/data/dataset-2_raise-up-left-hand_elderly_036
- bandai2/data/dataset-2_raise-up-left-hand_elderly_037
- bandai2/data/dataset-2_raise-up-left-hand_elderly_038
- bandai2/data/dataset-2_raise-up-left-hand_exhausted_034
- bandai2/data/dataset-2_raise-up-left-hand_exhausted_035
- bandai2/data/dataset-2_raise-up-left-hand_exhausted_036
- bandai2/data/dataset-2_raise-up-left-hand_exhausted_037
- bandai2/data/dataset-2_raise-up-left-hand_feminine_056
- bandai2/data/dataset-2_raise-up-left-hand_feminine_057
- bandai2/data/dataset-2_raise-up-left-hand_feminine_058
- bandai2/data/dataset-2_raise-up-left-hand_feminine_059
- bandai2/data/dataset-2_raise-up-left-hand_feminine_060
- bandai2/data/dataset-2_raise-up-left-hand_masculine_045
- bandai2/data/dataset-2_raise-up-left-hand_masculine_046
- bandai2/data/dataset-2_raise-up-left-hand_masculine_047
- bandai2/data/dataset-2_raise-up-left-hand_masculine_048
- bandai2/data/dataset-2_raise-up-left-hand_masculine_049
- bandai2/data/dataset-2_raise-up-left-hand_normal_064
- bandai2/data/dataset-2_raise-up-left-hand_normal_065
- bandai2/data/dataset-2_raise-up-left-hand_normal_066
- bandai2/data/dataset-2_raise-up-left-hand_normal_067
- bandai2/data/dataset-2_raise-up-left-hand_normal_068
- bandai2/data/dataset-2_raise-up-left-hand_normal_069
- bandai2/data/dataset-2_raise-up-left-hand_youthful_053
- bandai2/data/dataset-2_raise-up-left-hand_youthful_054
- bandai2/data/dataset-2_raise-up-left-hand_youthful_055
- bandai2/data/dataset-2_raise-up-left-hand_youthful_056
- bandai2/data/dataset-2_raise-up-left-hand_youthful_057
- bandai2/data/dataset-2_raise-up-right-hand_active_081
- bandai2/data/dataset-2_raise-up-right-hand_active_082
- bandai2/data/dataset-2_raise-up-right-hand_active_083
- bandai2/data/dataset-2_raise-up-right-hand_active_084
- bandai2/data/dataset-2_raise-up-right-hand_active_085
- bandai2/data/dataset-2_raise-up-right-hand_active_086
- bandai2/data/dataset-2_raise-up-right-hand_active_087
- bandai2/data/dataset-2_raise-up-right-hand_active_088
- bandai2/data/dataset-2_raise-up-right-hand_active_089
- bandai2/data/dataset-2_raise-up-right-hand_active_090
- bandai2/data/dataset-2_raise-up-right-hand_elderly_035
- bandai2/data/dataset-2_raise-up-right-hand_elderly_036
- bandai2/data/dataset-2_raise-up-right-hand_elderly_037
- bandai2/data/dataset-2_raise-up-right-hand_elderly_038
- bandai2/data/dataset-2_raise-up-right-hand_exhausted_033
- bandai2/data/dataset-2_raise-up-right-hand_exhausted_034
- bandai2/data/dataset-2_raise-up-right-hand_exhausted_035
- bandai2/data/dataset-2_raise-up-right-hand_exhausted_036
- bandai2/data/dataset-2_raise-up-right-hand_feminine_055
- bandai2/data/dataset-2_raise-up-right-hand_feminine_056
- bandai2/data/dataset-2_raise-up-right-hand_feminine_057
- bandai2/data/dataset-2_raise-up-right-hand_feminine_058
- bandai2/data/dataset-2_raise-up-right-hand_feminine_059
- bandai2/data/dataset-2_raise-up-right-hand_masculine_042
- bandai2/data/dataset-2_raise-up-right-hand_masculine_043
- bandai2/data/dataset-2_raise-up-right-hand_masculine_044
- bandai2/data/dataset-2_raise-up-right-hand_masculine_045
- bandai2/data/dataset-2_raise-up-right-hand_masculine_046
- bandai2/data/dataset-2_raise-up-right-hand_normal_067
- bandai2/data/dataset-2_raise-up-right-hand_normal_068
- bandai2/data/dataset-2_raise-up-right-hand_normal_069
- bandai2/data/dataset-2_raise-up-right-hand_normal_070
- bandai2/data/dataset-2_raise-up-right-hand_normal_071
- bandai2/data/dataset-2_raise-up-right-hand_normal_072
- bandai2/data/dataset-2_raise-up-right-hand_youthful_051
- bandai2/data/dataset-2_raise-up-right-hand_youthful_052
- bandai2/data/dataset-2_raise-up-right-hand_youthful_053
- bandai2/data/dataset-2_raise-up-right-hand_youthful_054
- bandai2/data/dataset-2_raise-up-right-hand_youthful_055
- bandai2/data/dataset-2_run_active_048
- bandai2/data/dataset-2_run_active_049
- bandai2/data/dataset-2_run_active_050
- bandai2/data/dataset-2_run_active_051
- bandai2/data/dataset-2_run_active_052
- bandai2/data/dataset-2_run_active_053
- bandai2/data/dataset-2_run_elderly_023
- bandai2/data/dataset-2_run_elderly_024
- bandai2/data/dataset-2_run_elderly_025
- bandai2/data/dataset-2_run_exhausted_034
- bandai2/data/dataset-2_run_exhausted_035
- bandai2/data/dataset-2_run_exhausted_036
- bandai2/data/dataset-2_run_exhausted_037
- bandai2/data/dataset-2_run_feminine_038
- bandai2/data/dataset-2_run_feminine_039
- bandai2/data/dataset-2_run_feminine_040
- bandai2/data/dataset-2_run_feminine_041
- bandai2/data/dataset-2_run_masculine_038
- bandai2/data/dataset-2_run_masculine_039
- bandai2/data/dataset-2_run_masculine_040
- bandai2/data/dataset-2_run_masculine_041
- bandai2/data/dataset-2_run_masculine_042
- bandai2/data/dataset-2_run_normal_043
- bandai2/data/dataset-2_run_normal_044
- bandai2/data/dataset-2_run_normal_045
- bandai2/data/dataset-2_run_normal_046
- bandai2/data/dataset-2_run_normal_047
- bandai2/data/dataset-2_run_youthful_038
- bandai2/data/dataset-2_run_youthful_039
- bandai2/data/dataset-2_run_youthful_040
- bandai2/data/dataset-2_run_youthful_041
- bandai2/data/dataset-2_walk-turn-left_active_033
- bandai2/data/dataset-2_walk-turn-left_active_034
- bandai2/data/dataset-2_walk-turn-left_active_035
- bandai2/data/dataset-2_walk-turn-left_active_036
- bandai2/data/dataset-2_walk-turn-left_elderly_026
- bandai2/data/dataset-2_walk-turn-left_elderly_027
- bandai2/data/dataset-2_walk-turn-left_elderly_028
- bandai2/data/dataset-2_walk-turn-left_exhausted_031
- bandai2/data/dataset-2_walk-turn-left_exhausted_032
- bandai2/data/dataset-2_walk-turn-left_exhausted_033
- bandai2/data/dataset-2_walk-turn-left_exhausted_034
- bandai2/data/dataset-2_walk-turn-left_feminine_026
- bandai2/data/dataset-2_walk-turn-left_feminine_027
- bandai2/data/dataset-2_walk-turn-left_feminine_028
- bandai2/data/dataset-2_walk-turn-left_masculine_025
- bandai2/data/dataset-2_walk-turn-left_masculine_026
- bandai2/data/dataset-2_walk-turn-left_masculine_027
- bandai2/data/dataset-2_walk-turn-left_normal_028
- bandai2/data/dataset-2_walk-turn-left_normal_029
- bandai2/data/dataset-2_walk-turn-left_normal_030
- bandai2/data/dataset-2_walk-turn-left_youthful_025
- bandai2/data/dataset-2_walk-turn-left_youthful_026
- bandai2/data/dataset-2_walk-turn-left_youthful_027
- bandai2/data/dataset-2_walk-turn-right_active_034
- bandai2/data/dataset-2_walk-turn-right_active_035
- bandai2/data/dataset-2_walk-turn-right_active_036
- bandai2/data/dataset-2_walk-turn-right_active_037
- bandai2/data/dataset-2_walk-turn-right_elderly_025
- bandai2/data/dataset-2_walk-turn-right_elderly_026
- bandai2/data/dataset-2_walk-turn-right_elderly_027
- bandai2/data/dataset-2_walk-turn-right_exhausted_030
- bandai2/data/dataset-2_walk-turn-right_exhausted_031
- bandai2/data/dataset-2_walk-turn-right_exhausted_032
- bandai2/data/dataset-2_walk-turn-right_exhausted_033
- bandai2/data/dataset-2_walk-turn-right_feminine_026
- bandai2/data/dataset-2_walk-turn-right_feminine_027
- bandai2/data/dataset-2_walk-turn-right_feminine_028
- bandai2/data/dataset-2_walk-turn-right_masculine_025
- bandai2/data/dataset-2_walk-turn-right_masculine_026
- bandai2/data/dataset-2_walk-turn-right_masculine_027
- bandai2/data/dataset-2_walk-turn-right_normal_029
- bandai2/data/dataset-2_walk-turn-right_normal_030
- bandai2/data/dataset-2_walk-turn-right_normal_031
- bandai2/data/dataset-2_walk-turn-right_youthful_025
- bandai2/data/dataset-2_walk-turn-right_youthful_026
- bandai2/data/dataset-2_walk-turn-right_youthful_027
- bandai2/data/dataset-2_walk_active_027
- bandai2/data/dataset-2_walk_active_028
- bandai2/data/dataset-2_walk_active_029
- bandai2/data/dataset-2_walk_elderly_014
- bandai2/data/dataset-2_walk_elderly_015
- bandai2/data/dataset-2_walk_exhausted_018
- bandai2/data/dataset-2_walk_exhausted_019
- bandai2/data/dataset-2_walk_exhausted_020
- bandai2/data/dataset-2_walk_feminine_022
- bandai2/data/dataset-2_walk_feminine_023
- bandai2/data/dataset-2_walk_feminine_024
- bandai2/data/dataset-2_walk_masculine_022
- bandai2/data/dataset-2_walk_masculine_023
- bandai2/data/dataset-2_walk_normal_021
- bandai2/data/dataset-2_walk_normal_022
- bandai2/data/dataset-2_walk_youthful_022
- bandai2/data/dataset-2_walk_youthful_023
- bandai2/data/dataset-2_walk_youthful_024
- bandai2/data/dataset-2_wave-both-hands_active_029
- bandai2/data/dataset-2_wave-both-hands_active_030
- bandai2/data/dataset-2_wave-both-hands_active_031
- bandai2/data/dataset-2_wave-both-hands_elderly_024
- bandai2/data/dataset-2_wave-both-hands_elderly_025
- bandai2/data/dataset-2_wave-both-hands_elderly_026
- bandai2/data/dataset-2_wave-both-hands_exhausted_026
- bandai2/data/dataset-2_wave-both-hands_exhausted_027
- bandai2/data/dataset-2_wave-both-hands_exhausted_028
- bandai2/data/dataset-2_wave-both-hands_feminine_022
- bandai2/data/dataset-2_wave-both-hands_feminine_023
- bandai2/data/dataset-2_wave-both-hands_feminine_024
- bandai2/data/dataset-2_wave-both-hands_masculine_023
- bandai2/data/dataset-2_wave-both-hands_masculine_024
- bandai2/data/dataset-2_wave-both-hands_masculine_025
- bandai2/data/dataset-2_wave-both-hands_normal_025
- bandai2/data/dataset-2_wave-both-hands_normal_026
- bandai2/data/dataset-2_wave-both-hands_normal_027
- bandai2/data/dataset-2_wave-both-hands_youthful_023
- bandai2/data/dataset-2_wave-both-hands_youthful_024
- bandai2/data/dataset-2_wave-both-hands_youthful_025
- bandai2/data/dataset-2_wave-left-hand_active_030
- bandai2/data/dataset-2_wave-left-hand_active_031
- bandai2/data/dataset-2_wave-left-hand_active_032
- bandai2/data/dataset-2_wave-left-hand_elderly_023
- bandai2/data/dataset-2_wave-left-hand_elderly_024
- bandai2/data/dataset-2_wave-left-hand_elderly_025
- bandai2/data/dataset-2_wave-left-hand_exhausted_025
- bandai2/data/dataset-2_wave-left-hand_exhausted_026
- bandai2/data/dataset-2_wave-left-hand_exhausted_027
- bandai2/data/dataset-2_wave-left-hand_feminine_022
- bandai2/data/dataset-2_wave-left-hand_feminine_023
- bandai2/data/dataset-2_wave-left-hand_feminine_024
- bandai2/data/dataset-2_wave-left-hand_masculine_023
- bandai2/data/dataset-2_wave-left-hand_masculine_024
- bandai2/data/dataset-2_wave-left-hand_masculine_025
- bandai2/data/dataset-2_wave-left-hand_normal_026
- bandai2/data/dataset-2_wave-left-hand_normal_027
- bandai2/data/dataset-2_wave-left-hand_normal_028
- bandai2/data/dataset-2_wave-left-hand_youthful_024
- bandai2/data/dataset-2_wave-left-hand_youthful_025
- bandai2/data/dataset-2_wave-left-hand_youthful_026
- bandai2/data/dataset-2_wave-right-hand_active_028
- bandai2/data/dataset-2_wave-right-hand_active_029
- bandai2/data/dataset-2_wave-right-hand_active_030
- bandai2/data/dataset-2_wave-right-hand_elderly_023
- bandai2/data/dataset-2_wave-right-hand_elderly_024
- bandai2/data/dataset-2_wave-right-hand_elderly_025
- bandai2/data/dataset-2_wave-right-hand_exhausted_026
- bandai2/data/dataset-2_wave-right-hand_exhausted_027
- bandai2/data/dataset-2_wave-right-hand_exhausted_028
- bandai2/data/dataset-2_wave-right-hand_feminine_023
- bandai2/data/dataset-2_wave-right-hand_feminine_024
- bandai2/data/dataset-2_wave-right-hand_feminine_025
- bandai2/data/dataset-2_wave-right-hand_masculine_023
- bandai2/data/dataset-2_wave-right-hand_masculine_024
- bandai2/data/dataset-2_wave-right-hand_masculine_025
- bandai2/data/dataset-2_wave-right-hand_normal_025
- bandai2/data/dataset-2_wave-right-hand_normal_026
- bandai2/data/dataset-2_wave-right-hand_normal_027
- bandai2/data/dataset-2_wave-right-hand_youthful_024
- bandai2/data/dataset-2_wave-right-hand_youthful_025
- bandai2/data/dataset-2_wave-right-hand_youthful_026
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
  bandai2/data/dataset-2_raise-up-both-hands_active_093: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_active_094: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_active_095: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_active_096: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_active_097: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_active_098: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_active_099: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_active_100: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_active_101: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_active_102: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_elderly_036: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_elderly_037: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_elderly_038: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_elderly_039: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_exhausted_037: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_exhausted_038: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_exhausted_039: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_exhausted_040: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_feminine_056: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_feminine_057: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_feminine_058: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_feminine_059: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_feminine_060: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_masculine_053: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_masculine_054: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_masculine_055: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_masculine_056: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_masculine_057: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_masculine_058: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_normal_069: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_normal_070: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_normal_071: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_normal_072: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_normal_073: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_normal_074: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_youthful_057: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_youthful_058: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_youthful_059: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_youthful_060: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-both-hands_youthful_061: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_active_095: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_active_096: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_active_097: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_active_098: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_active_099: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_active_100: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_active_101: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_active_102: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_active_103: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_active_104: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_elderly_039: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_elderly_040: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_elderly_041: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_elderly_042: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_exhausted_038: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_exhausted_039: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_exhausted_040: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_exhausted_041: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_feminine_061: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_feminine_062: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_feminine_063: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_feminine_064: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_feminine_065: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_masculine_050: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_masculine_051: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_masculine_052: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_masculine_053: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_masculine_054: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_normal_070: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_normal_071: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_normal_072: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_normal_073: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_normal_074: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_normal_075: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_normal_076: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_youthful_058: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_youthful_059: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_youthful_060: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_youthful_061: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-left-hand_youthful_062: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_active_091: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_active_092: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_active_093: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_active_094: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_active_095: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_active_096: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_active_097: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_active_098: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_active_099: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_active_100: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_elderly_039: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_elderly_040: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_elderly_041: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_elderly_042: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_exhausted_037: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_exhausted_038: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_exhausted_039: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_exhausted_040: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_feminine_060: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_feminine_061: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_feminine_062: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_feminine_063: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_feminine_064: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_feminine_065: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_masculine_047: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_masculine_048: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_masculine_049: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_masculine_050: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_masculine_051: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_normal_073: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_normal_074: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_normal_075: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_normal_076: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_normal_077: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_normal_078: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_normal_079: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_youthful_056: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_youthful_057: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_youthful_058: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_youthful_059: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_raise-up-right-hand_youthful_060: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_active_054: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_active_055: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_active_056: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_active_057: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_active_058: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_active_059: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_elderly_026: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_elderly_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_elderly_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_exhausted_038: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_exhausted_039: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_exhausted_040: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_exhausted_041: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_feminine_042: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_feminine_043: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_feminine_044: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_feminine_045: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_masculine_043: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_masculine_044: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_masculine_045: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_masculine_046: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_masculine_047: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_normal_048: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_normal_049: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_normal_050: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_normal_051: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_normal_052: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_youthful_042: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_youthful_043: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_youthful_044: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_run_youthful_045: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_active_037: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_active_038: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_active_039: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_active_040: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_active_041: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_elderly_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_elderly_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_elderly_031: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_exhausted_035: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_exhausted_036: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_exhausted_037: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_exhausted_038: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_exhausted_039: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_feminine_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_feminine_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_feminine_031: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_masculine_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_masculine_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_masculine_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_normal_031: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_normal_032: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_normal_033: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_normal_034: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_youthful_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_youthful_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-left_youthful_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_active_038: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_active_039: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_active_040: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_active_041: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_elderly_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_elderly_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_elderly_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_exhausted_034: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_exhausted_035: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_exhausted_036: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_exhausted_037: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_feminine_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_feminine_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_feminine_031: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_masculine_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_masculine_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_masculine_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_normal_032: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_normal_033: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_normal_034: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_normal_035: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_youthful_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_youthful_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk-turn-right_youthful_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_active_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_active_031: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_active_032: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_elderly_016: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_elderly_017: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_exhausted_021: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_exhausted_022: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_exhausted_023: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_feminine_025: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_feminine_026: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_feminine_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_masculine_024: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_masculine_025: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_normal_023: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_normal_024: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_youthful_025: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_youthful_026: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_walk_youthful_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_active_032: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_active_033: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_active_034: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_active_035: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_elderly_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_elderly_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_elderly_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_exhausted_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_exhausted_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_exhausted_031: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_feminine_025: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_feminine_026: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_feminine_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_masculine_026: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_masculine_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_masculine_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_normal_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_normal_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_normal_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_youthful_026: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_youthful_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-both-hands_youthful_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_active_033: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_active_034: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_active_035: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_active_036: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_elderly_026: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_elderly_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_elderly_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_exhausted_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_exhausted_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_exhausted_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_feminine_025: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_feminine_026: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_feminine_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_masculine_026: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_masculine_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_masculine_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_normal_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_normal_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_normal_031: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_youthful_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_youthful_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-left-hand_youthful_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_active_031: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_active_032: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_active_033: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_active_034: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_elderly_026: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_elderly_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_elderly_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_exhausted_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_exhausted_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_exhausted_031: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_feminine_026: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_feminine_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_feminine_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_masculine_026: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_masculine_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_masculine_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_normal_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_normal_029: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_normal_030: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_youthful_027: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_youthful_028: 'a bandai2 test take: this split tests on CMU'
  bandai2/data/dataset-2_wave-right-hand_youthful_029: 'a bandai2 test take: this split tests on CMU'
