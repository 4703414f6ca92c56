# Table 4: the share of PMR steps at R = 8, and the number of steps R at 25 % PMR, on the
# former shipped HAN pair (pretrained/had_cmu, CMU data): evaluation only. Seeds: the sampler's noise.
# R = 1000 is sweeps/table4_r1000.yaml (on a subset of takes by default: it is 125x R = 8).
name: table4_pmr_steps
kind: evaluate
table: table4
checkpoint: pretrained/had_cmu/checkpoints/best.ckpt  # the results/ tables; or runs/had/checkpoints/best.ckpt after `make fit`
splits: [val, test]
metric: mpjpe
direction: minimize
sampler: grid
seeds: [1234, 1235, 1236]
overrides: [sampler.phases=had]
space:
  row:
    share25_r8: [sampler.pmr_share=0.25, sampler.steps=8]
    share50_r8: [sampler.pmr_share=0.5, sampler.steps=8]
    share75_r8: [sampler.pmr_share=0.75, sampler.steps=8]
    share25_r2: [sampler.pmr_share=0.25, sampler.steps=2]
    share25_r5: [sampler.pmr_share=0.25, sampler.steps=5]
    share25_r10: [sampler.pmr_share=0.25, sampler.steps=10]
    share25_r100: [sampler.pmr_share=0.25, sampler.steps=100]
