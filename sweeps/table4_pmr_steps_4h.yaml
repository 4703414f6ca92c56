# Table 4 on the default data: the share of PMR steps at R = 8, and the number of steps R at
# 25 % PMR, on the shipped HAN pair of the default data (pretrained/had_default: 2048 steps on
# CMU + bandai2; 294 test and 281 val takes). Evaluation only (table4_pmr_steps.yaml: the CMU
# pair). Seeds: the sampler's noise. R = 100 is 12.5x R = 8's work: ~10 min a trial here.
# results/table3_4h*.md and table4_4h*.md were made with had_default before the wrists' FK term
# became the default (its checkpoint: git show ae29289:pretrained/had_default/checkpoints/best.ckpt);
# run on today's pretrained/had_default, this file scores the shipped pair with the term.
name: table4_pmr_steps_4h
kind: evaluate
table: table4
checkpoint: pretrained/had_default/checkpoints/best.ckpt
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
