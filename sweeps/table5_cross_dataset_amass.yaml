# Table 5 as in the paper, for AMASS users: train on two of CMU / BMLrub / HDM05, test on
# the third, HAD and AGRoL at the paper's sizes (a GPU job). Give the data on the command line:
#   python -m had_lightning sweep sweeps/table5_cross_dataset_amass.yaml \
#       data.sources=[/data/AMASS] data.smplh_model=/models/smplh/male/model.npz
name: table5_cross_dataset_amass
kind: train
table: table5
metric: mpjpe
direction: minimize
sampler: grid
seeds: [0, 1, 2]
overrides: [trainer.enable_progress_bar=false]
space:
  method:
    had: [experiment=paper, method=had]
    agrol: [experiment=agrol, method=agrol]
  fold:
    CMU: [data.split=configs/data/splits/amass_cross_CMU.yaml, data.cache_dir=cache/amass_cross_CMU]
    BioMotionLab_NTroje: [data.split=configs/data/splits/amass_cross_BioMotionLab_NTroje.yaml, data.cache_dir=cache/amass_cross_BioMotionLab_NTroje]
    MPI_HDM05: [data.split=configs/data/splits/amass_cross_MPI_HDM05.yaml, data.cache_dir=cache/amass_cross_MPI_HDM05]
