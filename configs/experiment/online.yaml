# Online HAD (issue 14): a short window so that each new tracking frame re-samples 48
# frames (0.8 s at 60 fps) instead of 196; the sampler's steps are a test-time choice
# (`sampler.steps`, `stream --steps`). Everything else is the default CPU-sized pair.
name: had_online
run_dir: runs/had_online
data: {window: 48}
