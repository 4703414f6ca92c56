# A leaner HAN pair for offline cost (issue 14 §2): the same method (LSM, IFE, TFP, HMR,
# IS, PMR/AMR) at D = 128 with one IFE block and 64-wide HMR encoders, 1.25 M parameters
# for the pair (AGRoL at the CPU size: 1.24 M). `bench`'s han_sizes (bench.json) timed this
# pair at 0.69 of the default pair's time per pose. Trained (2048 steps, 14.3 min against the
# default pair's 24.2) it loses accuracy: val MPJPE 4.96 cm at R = 8 against the default pair's
# 4.10 and AGRoL's 4.81, at 0.99-1.28x AGRoL's time per pose (RESULTS.md, session 7).
name: had_lean
run_dir: runs/had_lean
han: {latent_dim: 128, ife_blocks: 1, hmr_dim: 64}
train: {keep_every_n_steps: 512}
