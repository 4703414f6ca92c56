# Table 5 on the bundled data, fold by performer: no take of the test subjects is in training.
# Test: CMU's ASF/AMC subjects 01, 02 and 11 (every take of theirs here: playground jumps,
# climbing and swings, walks and runs, a kick; 8.6 min), captured in CMU's lab by other
# people than the rest. Train: the Daz-converted dance and martial-arts takes (salsa couples
# 60/61, the Indian-dance and martial-arts performers) and subject 131's stylised walks.
# Validation: a few training-type takes (salsa partners 03/18 together; no take of a test
# subject, so best.ckpt is not chosen on them). Unlisted takes (the MotionBuilder duplicates, the Daz rest
# pose) are not used. Written from bundled_motion_locomotion.yaml's take lists.
default: none
train:
- cmu/bvh/daz/indian/04
- cmu/bvh/daz/indian/06
- cmu/bvh/daz/indian/07
- cmu/bvh/daz/indian/08
- cmu/bvh/daz/indian/13
- cmu/bvh/daz/indian/14
- cmu/bvh/daz/martial/03
- cmu/bvh/daz/martial/04
- cmu/bvh/daz/martial/05
- cmu/bvh/daz/martial/06
- cmu/bvh/daz/martial/08
- cmu/bvh/daz/martial/09
- cmu/bvh/daz/martial/10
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
- cmu/bvh/max/131_01
- cmu/bvh/max/131_02
- cmu/bvh/max/131_03
val:
- cmu/bvh/daz/salsa/03
- cmu/bvh/daz/salsa/18
- cmu/bvh/daz/indian/15
- cmu/bvh/daz/martial/07
test:
- cmu/asfamc/01/01_12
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
- cmu/asfamc/11/11_01
