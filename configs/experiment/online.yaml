# Online HAD (issue 14): a short window so that each new tracking frame re-samples 48
# frames (0.8 s at 60 fps) instead of 196; the sampler's steps and PMR share are test-time
# choices (`sampler.steps`, `sampler.pmr_share`, `stream --steps`). Everything else is the
# default CPU-sized pair. `pretrained/had_online` is this run on the default data, shipped
# with `sampler.steps=6 sampler.pmr_share=0` (AMR-only, 6 calls a frame; chosen on val,
# RESULTS.md session 7).
name: had_online
run_dir: runs/had_online
data: {window: 48}
