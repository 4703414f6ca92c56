# Table 5 cross-dataset fold: train on CMU, BioMotionLab_NTroje; test on MPI_HDM05 (all of its takes).
# Every 20th training take is held out for validation.
default: none
folders:
  train: [CMU, BioMotionLab_NTroje]
  test: [MPI_HDM05]
val_every: 20
