# Table 3: HAD's two phases, PMR only, AMR only and both, on the shipped HAN pair
# (pretrained/had_cmu: the former default config trained 16 epochs on the CMU data): evaluation only, no
# retraining. R = 8 with 25 % PMR (the paper's setting). The seeds are the sampler's noise seeds (eval.seed): one trained pair, so the
# ± is sampling noise, not training noise. The objective is val MPJPE; both splits are kept.
name: table3_phases
kind: evaluate
table: table3
checkpoint: pretrained/had_cmu/checkpoints/best.ckpt  # the results/ tables; or runs/had/checkpoints/best.ckpt after `make fit`
splits: [val, test]
metric: mpjpe
direction: minimize
sampler: grid
seeds: [1234, 1235, 1236]
overrides: [sampler.steps=8, sampler.pmr_share=0.25]
space:
  sampler.phases: [had, pmr_only, amr_only]
