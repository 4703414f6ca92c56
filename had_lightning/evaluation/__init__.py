"""The protocol's evaluation loop and the reference rows of every table."""

from .loop import (
    DEFAULT_BATCH_SIZE,
    DEFAULT_WINDOW,
    EvalResult,
    EvalSequence,
    Predictor,
    Window,
    align_to_head,
    check_sequences,
    evaluate,
    head_aligned_positions,
    make_windows,
    predict_sequences,
    render_table,
)
from .reference import HEAD_ORIENTATION, MeanPosePredictor, evaluate_ground_truth
