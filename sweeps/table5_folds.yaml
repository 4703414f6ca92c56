# Table 5 on this data as one sweep (issue 22): every method, 2 seeds, the same budget, on
# three folds, plain, with the training-crop augmentation (configs/augment/full.yaml), with
# the wrists' FK loss term (configs/remedy/hands.yaml), as each method ships, and as it ships
# seeing the trackers on the floor (configs/remedy/floor.yaml), with its hands turned on
# the forearm (configs/remedy/wrist_bend.yaml), with an average of its weights (train.ema_decay) or
# with dropout (han.dropout, agrol.dropout):
#   bandai2_to_cmu  train on bandai2 (3.5 h; walks, runs, turns, waves, raised hands), test on
#                   the 8 CMU test takes (another studio, other motion)
#   cmu_to_bandai2  train on CMU (24 min), test on bandai2's 286 test clips
#   cmu_subjects    train on CMU's dance / martial-arts performers and subject 131, test on
#                   every take of subjects 01, 02 and 11 (none of theirs in training)
# 1024 steps a trial (16 epochs of 64 crops of 196 frames), seeds 0 and 1. CPU sizes: HAD as
# `make fit`, AGRoL 6 x 256 at batch 64 (as results/cross), AGRoL-MLP and AvatarPoser as
# their experiments. Each fold has its own cache (prepared on first use).
# Cost here (2 cores, one trial at a time): a HAD trial ~15-25 min, AGRoL ~11, AvatarPoser
# ~30-45 (its 256 steps of 256 windows): the 24 trials of one recipe are ~8-10 h, so run it in
# parts (Table 5's headline: --only recipe=shipped --only fold=bandai2_to_cmu, then the other
# folds), resuming across sessions (a killed trial resumes from its last.ckpt; run with --keep so that
# each finished trial's records land in results/sweeps/, which a fresh checkout still has). The HAD and AGRoL cells of the
# cmu_to_bandai2 fold were also trained by hand with the same overrides (runs/remedies,
# RESULTS.md "Remedies for new motion"), in fit's two processes. A trial trains as the fit
# command does (fit_in: command: two DDP processes here, 1.2x one process's samples/s); the
# trials run before fit_in existed trained in the worker's one process.
name: table5_folds
kind: train
fit_in: command
table: table5
metric: mpjpe
direction: minimize
sampler: grid
seeds: [0, 1]
overrides: [trainer.enable_progress_bar=false, train.max_epochs=16, eval.every_n_epochs=4]
space:
  method:
    had: [method=had]
    agrol: [experiment=agrol, method=agrol, agrol.latent_dim=256, agrol.num_blocks=6, data.batch_size=64]
    agrol_mlp: [experiment=agrol_mlp, method=agrol_mlp]
    avatarposer: [experiment=avatarposer, method=avatarposer]
  fold:
    cmu_to_bandai2: [data.split=configs/data/splits/cmu_to_bandai2.yaml, data.cache_dir=cache/cmu_to_bandai2]
    bandai2_to_cmu: [data.split=configs/data/splits/bandai2_to_cmu.yaml, data.cache_dir=cache/bandai2_to_cmu]
    cmu_subjects: [data.split=configs/data/splits/cmu_subjects.yaml, data.cache_dir=cache/cmu_subjects]
  recipe:
    plain: [train.position_loss.hand_weight=0.0]  # the recipe before the wrists' term became the default
    augmented: [data.augment.mirror=0.5, data.augment.yaw=true, data.augment.scale=0.1, data.augment.time_warp=0.2,
                data.augment.tracker_noise_m=0.003, data.augment.tracker_noise_deg=1.0, train.position_loss.hand_weight=0.0]
    # configs/remedy/hands.yaml: the wrists' FK term (AvatarPoser's own FK loss has no such switch:
    # its hands trial repeats its plain one; run --only method=had,agrol,agrol_mlp --only recipe=hands)
    hands: [train.position_loss.hand_weight=10.0]
    # each method as it ships (its experiment's defaults): HAD and AGRoL with the wrists' term,
    # AGRoL-MLP without it (experiment=agrol_mlp), AvatarPoser with its own FK loss. Table 5's
    # headline: --only recipe=shipped
    shipped: []
    # as shipped, each network seeing the trackers on the floor around the head
    # (configs/remedy/floor.yaml: a take moved along the floor is the same input)
    floor: [han.input_frame=floor, agrol.input_frame=floor, avatarposer.input_frame=floor]
    # HAD as the paper's words say it (configs/experiment/paper_literal.yaml; HAD only: run
    # --only method=had --only recipe=paper_literal): beside plain, the fidelity switches on the folds
    paper_literal: [experiment=paper_literal]
    # as shipped, with an exponential moving average of the weights (training/ema.py): the
    # average is validated, checkpointed and tested
    ema: [train.ema_decay=0.999]
    # as shipped, each hand turned on its forearm by up to 25 deg per crop
    # (configs/remedy/wrist_bend.yaml: bandai2's hands sit ~21 deg bent, CMU's ~6)
    wrist_bend: [data.augment.wrist_bend_deg=25.0]
    # as shipped, with dropout 0.1 on every block's branches (docs/training.md "Dropout and
    # weight decay"; AvatarPoser's transformer has its own 0.1 already)
    dropout: [han.dropout=0.1, agrol.dropout=0.1]
