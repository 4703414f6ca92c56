# Table 3 on the default data: HAD's two phases, PMR only, AMR only and both, on the shipped
# HAN pair of the default data (pretrained/had_default: 2048 steps on CMU + bandai2; 294 test
# and 281 val takes). Evaluation only, no retraining (table3_phases.yaml: the CMU pair). R = 8 with 25 % PMR (the paper's setting). The seeds are the sampler's noise seeds (eval.seed): one trained pair, so the
# ± is sampling noise, not training noise. The objective is val MPJPE; both splits are kept.
# results/table3_4h*.md and table4_4h*.md were made with had_default before the wrists' FK term
# became the default (its checkpoint: git show ae29289:pretrained/had_default/checkpoints/best.ckpt);
# run on today's pretrained/had_default, this file scores the shipped pair with the term.
name: table3_phases_4h
kind: evaluate
table: table3
checkpoint: pretrained/had_default/checkpoints/best.ckpt
splits: [val, test]
metric: mpjpe
direction: minimize
sampler: grid
seeds: [1234, 1235, 1236]
overrides: [sampler.steps=8, sampler.pmr_share=0.25]
space:
  sampler.phases: [had, pmr_only, amr_only]
