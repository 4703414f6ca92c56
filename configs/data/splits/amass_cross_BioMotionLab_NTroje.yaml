# Table 5 cross-dataset fold: train on CMU, MPI_HDM05; test on BioMotionLab_NTroje (all of its takes).
# Every 20th training take is held out for validation.
default: none
folders:
  train: [CMU, MPI_HDM05]
  test: [BioMotionLab_NTroje]
val_every: 20
