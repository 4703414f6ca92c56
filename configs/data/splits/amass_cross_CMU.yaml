# Table 5 cross-dataset fold: train on BioMotionLab_NTroje, MPI_HDM05; test on CMU (all of its takes).
# Every 20th training take is held out for validation.
default: none
folders:
  train: [BioMotionLab_NTroje, MPI_HDM05]
  test: [CMU]
val_every: 20
