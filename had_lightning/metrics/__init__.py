"""The benchmark protocol's metrics (protocol.md, "Evaluation"), exactly as published.

``protocol_metrics`` scores one sequence; ``ProtocolMetrics`` accumulates many, and
the per-metric classes one each. Units: MPJRE deg; MPJPE, Hand/Upper/Lower/Root PE cm;
MPJVE cm/s; Jitter, Upper/Lower Jitter and GT Jitter 10^2 m/s^3.

The torchmetrics classes (``classes``) are imported on first use, so scoring with the
functions (what inference and the apps do) needs no torchmetrics.
"""

from .functional import (
    ALL_JOINTS,
    METRIC_INFO,
    METRIC_KEYS,
    NON_ROOT_JOINTS,
    TABLE1_KEYS,
    MetricInfo,
    Rot6dConversion,
    SumCount,
    geodesic_rotation_error,
    gt_jitter,
    hand_pe,
    jitter,
    lower_jitter,
    lower_pe,
    mpjpe,
    mpjre,
    mpjve,
    position_error,
    protocol_metric_tensors,
    protocol_metrics,
    reference_matrix_to_axis_angle,
    root_pe,
    rot6d_to_axis_angle_reference,
    upper_jitter,
    upper_pe,
)

#: Table display names by key ("MPJRE", ..., "GT Jitter").
METRIC_DISPLAY_NAMES: dict[str, str] = {key: info.name for key, info in METRIC_INFO.items()}
#: Units by key ("deg", "cm", "cm/s", "10² m/s³").
METRIC_UNITS: dict[str, str] = {key: info.unit for key, info in METRIC_INFO.items()}

#: The torchmetrics accumulators (``classes``), imported on first use.
_CLASSES = ("MPJPE", "MPJRE", "MPJVE", "GeodesicRotationError", "HandPE", "Jitter", "LowerJitter", "LowerPE",
            "PositionError", "ProtocolMetrics", "RootPE", "SequenceMeanMetric", "UpperJitter", "UpperPE")


def __getattr__(name: str):
    if name in _CLASSES:
        from . import classes

        return getattr(classes, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
