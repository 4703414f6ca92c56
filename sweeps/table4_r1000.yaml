# Table 4's R = 1000 row (25 % PMR), beside R = 8 on the same takes, on the shipped HAN
# pair (pretrained/had_cmu, CMU data): evaluation only. R = 1000 calls a HAN 1250 times per window
# (R = 8: 10): on 2 CPU cores these 4 takes (4014 of the test split's 10728 frames) took
# ~2 min a seed, the whole split would take ~6 min a seed, so by default this scores a
# subset of the test takes, one of each motion type. Delete `takes` to score the
# whole split (or run it on a GPU); the tables keep subset rows apart from whole-split rows.
name: table4_r1000
kind: evaluate
table: table4
checkpoint: pretrained/had_cmu/checkpoints/best.ckpt  # the results/ tables; or runs/had/checkpoints/best.ckpt after `make fit`
splits: [test]
takes: [cmu/asfamc/01/01_14, cmu/bvh/daz/salsa/10, cmu/bvh/daz/indian/13, cmu/bvh/daz/martial/04]
metric: mpjpe
direction: minimize
sampler: grid
seeds: [1234, 1235, 1236]
overrides: [sampler.phases=had, sampler.pmr_share=0.25]
space:
  sampler.steps: [8, 1000]
