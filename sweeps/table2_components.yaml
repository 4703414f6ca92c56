# Table 2: HAN's components (LSM, IFE, TFP, HMR; SP/AP heads) and intermediate supervision.
# One HAN per trial at the main job's CPU sizes (config.py), three training seeds per row,
# each 16 epochs (1024 steps; `make fit`'s pair has 32) on the default 4 h data (CMU +
# bandai2): 27 trainings with --workers 2 on 2 cores (RESULTS.md, session 6, says how long).
# The CMU-only table of session 3 (results/cmu_384/) trained 6 epochs (384 steps).
# The rows are models/han.py's table2_variants() (tests/test_sweeps.py checks they agree);
# "w/o IS" trains on L_final alone (Eq. 16). The objective is val MPJPE at the best
# checkpoint; the table reads the test split.
name: table2_components
kind: train
table: table2
metric: mpjpe
direction: minimize
sampler: grid
seeds: [0, 1, 2]
overrides: [trainer.enable_progress_bar=false, train.max_epochs=16, eval.every_n_epochs=4, train.position_loss.hand_weight=0.0]
space:
  row:
    lsm: [method=han_sp, han.head=sp, han.ife=false, han.tfp=false, han.hmr=false]
    lsm_ife: [method=han_sp, han.head=sp, han.ife=true, han.tfp=false, han.hmr=false]
    lsm_tfp: [method=han_sp, han.head=sp, han.ife=false, han.tfp=true, han.hmr=false]
    lsm_ife_tfp_sp: [method=han_sp, han.head=sp, han.ife=true, han.tfp=true, han.hmr=false]
    lsm_ife_tfp_ap: [method=han_ap, han.head=ap, han.ife=true, han.tfp=true, han.hmr=false]
    han_sp_wo_is: [method=han_sp, han.head=sp, han.ife=true, han.tfp=true, han.hmr=true, train.intermediate_supervision=false]
    han_sp_w_is: [method=han_sp, han.head=sp, han.ife=true, han.tfp=true, han.hmr=true, train.intermediate_supervision=true]
    han_ap_wo_is: [method=han_ap, han.head=ap, han.ife=true, han.tfp=true, han.hmr=true, train.intermediate_supervision=false]
    han_ap_w_is: [method=han_ap, han.head=ap, han.ife=true, han.tfp=true, han.hmr=true, train.intermediate_supervision=true]
