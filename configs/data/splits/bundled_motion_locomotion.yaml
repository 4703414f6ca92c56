# Table 5 on the bundled data, fold by motion type: train on dance + athletic, test on locomotion.
# Motion types (take ids as in configs/data/splits/bundled.yaml):
#   dance: daz/salsa and daz/indian (17.7 min)
#   athletic: daz/martial, asfamc 01 (playground: jumps, climbing, swings) and asfamc 11 (kick) (10.2 min)
#   locomotion: asfamc 02 (walks, runs) and max 131 (stylised walks, hops) (2.2 min)
# Validation: a few training-type takes (salsa partners 03/18 together). Unlisted takes
# (the MotionBuilder duplicates, the Daz rest pose) are not used.
default: none
train:
  - cmu/bvh/daz/indian/04
  - cmu/bvh/daz/indian/06
  - cmu/bvh/daz/indian/07
  - cmu/bvh/daz/indian/08
  - cmu/bvh/daz/indian/13
  - cmu/bvh/daz/indian/14
  - cmu/bvh/daz/salsa/01
  - cmu/bvh/daz/salsa/02
  - cmu/bvh/daz/salsa/04
  - cmu/bvh/daz/salsa/05
  - cmu/bvh/daz/salsa/06
  - cmu/bvh/daz/salsa/07
  - cmu/bvh/daz/salsa/09
  - cmu/bvh/daz/salsa/10
  - cmu/bvh/daz/salsa/11
  - cmu/bvh/daz/salsa/12
  - cmu/bvh/daz/salsa/13
  - cmu/bvh/daz/salsa/14
  - cmu/bvh/daz/salsa/15
  - cmu/bvh/daz/salsa/16
  - cmu/bvh/daz/salsa/17
  - cmu/bvh/daz/salsa/19
  - cmu/bvh/daz/salsa/20
  - cmu/bvh/daz/salsa/21
  - cmu/bvh/daz/salsa/22
  - cmu/bvh/daz/salsa/24
  - cmu/bvh/daz/salsa/25
  - cmu/bvh/daz/salsa/26
  - cmu/bvh/daz/salsa/27
  - cmu/bvh/daz/salsa/28
  - cmu/bvh/daz/salsa/29
  - cmu/bvh/daz/salsa/30
  - cmu/asfamc/01/01_01
  - cmu/asfamc/01/01_02
  - cmu/asfamc/01/01_03
  - cmu/asfamc/01/01_04
  - cmu/asfamc/01/01_05
  - cmu/asfamc/01/01_06
  - cmu/asfamc/01/01_07
  - cmu/asfamc/01/01_08
  - cmu/asfamc/01/01_09
  - cmu/asfamc/01/01_10
  - cmu/asfamc/01/01_11
  - cmu/asfamc/01/01_13
  - cmu/asfamc/01/01_14
  - cmu/asfamc/11/11_01
  - cmu/bvh/daz/martial/03
  - cmu/bvh/daz/martial/04
  - cmu/bvh/daz/martial/05
  - cmu/bvh/daz/martial/06
  - cmu/bvh/daz/martial/08
  - cmu/bvh/daz/martial/09
  - cmu/bvh/daz/martial/10
val:
  - cmu/bvh/daz/salsa/03
  - cmu/bvh/daz/salsa/18
  - cmu/bvh/daz/indian/15
  - cmu/bvh/daz/martial/07
  - cmu/asfamc/01/01_12
test:
  - cmu/asfamc/02/02_01
  - cmu/asfamc/02/02_02
  - cmu/asfamc/02/02_03
  - cmu/asfamc/02/02_04
  - cmu/asfamc/02/02_05
  - cmu/asfamc/02/02_06
  - cmu/asfamc/02/02_07
  - cmu/asfamc/02/02_08
  - cmu/asfamc/02/02_09
  - cmu/asfamc/02/02_10
  - cmu/bvh/max/131_01
  - cmu/bvh/max/131_02
  - cmu/bvh/max/131_03
