# AMASS protocol 1 (AvatarPoser's split files; ../shared/reference/amass-splits):
# BMLrub 2754/307, CMU 1867/207, HDM05 193/22 train/test sequences. Point the source at
# the AMASS root holding CMU/, BioMotionLab_NTroje/ and MPI_HDM05/. Every 20th training
# take is held out for validation (the protocol has no val split).
default: none
val_every: 20
lists:
  train: [amass_protocol1/CMU_train.txt, amass_protocol1/BioMotionLab_NTroje_train.txt, amass_protocol1/MPI_HDM05_train.txt]
  test: [amass_protocol1/CMU_test.txt, amass_protocol1/BioMotionLab_NTroje_test.txt, amass_protocol1/MPI_HDM05_test.txt]
