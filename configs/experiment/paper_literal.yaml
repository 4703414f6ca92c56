# HAD as the paper's words say it, where this project reads them otherwise (issue 22 §5), at
# the default (CPU) sizes so it trains beside the default recipe:
#   train.loss squared_l2       Eq. (3) as written, the squared L2 (default: AGRoL's per-joint L2 norm)
#   han.hmr_residual false      Eqs. (6)-(11) as written: HMR predicts the motion (default: a correction)
#   han.tfp_upsample time_mlp   "an MLP" restores the length: a learned map over time (default:
#                               interpolation then a per-frame MLP)
#   train.optim.grad_clip 0     no clip (the paper names none; default 1.0 per network)
#   data.short_takes drop       protocol.md: training drops takes shorter than N (default: pad them)
#   train.position_loss 0       the rotations' loss alone, Eq. (16) (default: + 10 x the wrists' FK error)
# Run it beside the default:  python -m had_lightning fit experiment=paper_literal
name: had_paper_literal
run_dir: runs/had_paper_literal
train: {loss: squared_l2, optim: {grad_clip: 0.0}, position_loss: {weight: 0.0, hand_weight: 0.0}}
han: {hmr_residual: false, tfp_upsample: time_mlp}
data: {short_takes: drop}
