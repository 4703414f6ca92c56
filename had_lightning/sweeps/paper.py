"""The HAD paper's Tables 1-5, transcribed as data (units as METRIC_INFO: deg, cm, cm/s, 10² m/s³).

A missing entry ("-" in the paper) is None. Values are as printed; the text of Sec. 4.5
says HAD's jitter in Table 3 is "4.62" where the table prints 4.61 (the table is kept).
"""

from __future__ import annotations

#: Each column the tables show, named and in the unit of Sec. 4.2 (= metrics.METRIC_INFO, a
#: test checks; kept here so the tables and notebooks need not import torch).
METRICS: dict[str, tuple[str, str]] = {
    "mpjre": ("MPJRE", "deg"), "mpjpe": ("MPJPE", "cm"), "mpjve": ("MPJVE", "cm/s"), "hand_pe": ("Hand PE", "cm"),
    "upper_pe": ("Upper PE", "cm"), "lower_pe": ("Lower PE", "cm"), "root_pe": ("Root PE", "cm"),
    "jitter": ("Jitter", "10² m/s³"), "upper_jitter": ("Upper Jitter", "10² m/s³"),
    "lower_jitter": ("Lower Jitter", "10² m/s³"),
}

TABLE1_COLUMNS = ("mpjre", "mpjpe", "mpjve", "hand_pe", "upper_pe", "lower_pe", "root_pe",
                  "jitter", "upper_jitter", "lower_jitter")


def _row(*values: float | None, keys: tuple[str, ...] = TABLE1_COLUMNS) -> dict[str, float | None]:
    assert len(values) == len(keys)
    return dict(zip(keys, values))


_ = None
#: Table 1: method -> metrics on AMASS (protocol 1). Keys are our method names where we have one.
TABLE1: dict[str, dict[str, float | None]] = {
    "LoBSTr": _row(10.69, 9.02, 44.97, _, _, _, _, _, _, _),
    "CoolMoves": _row(5.20, 7.83, 100.54, _, _, _, _, _, _, _),
    "VAE-HMD": _row(4.11, 6.83, 37.99, _, _, _, _, _, _, _),
    "avatarposer": _row(3.08, 4.18, 27.70, 2.12, 1.81, 7.59, 3.34, 14.49, 7.36, 24.81),
    "DAP": _row(2.69, 3.68, 24.03, _, _, _, _, _, _, _),
    "agrol_mlp": _row(2.69, 3.93, 22.85, 2.62, 1.89, 6.88, 3.35, 13.01, 9.13, 18.61),
    "agrol": _row(2.66, 3.71, 18.59, 1.31, 1.55, 6.84, 3.36, 7.26, 5.88, 9.27),
    "han_sp": _row(2.41, 3.31, 16.59, 1.75, 1.50, 5.91, 2.87, 4.69, 3.93, 5.78),
    "han_ap": _row(2.40, 3.18, 16.42, 1.15, 1.37, 5.79, 2.90, 7.35, 5.66, 9.79),
    "had": _row(2.29, 3.03, 15.45, 1.15, 1.30, 5.52, 2.71, 4.61, 3.86, 5.70),
    "GT": _row(0, 0, 0, 0, 0, 0, 0, 4.00, 3.65, 4.52),
}
#: How the paper names each method.
#: Sec. 4.4's own wording of HAD against AGRoL (%): MPJPE, and jitter in excess of GT's.
TABLE1_TEXT_CHANGES = {"MPJPE": -18.87, "excess jitter (J - J_GT)": -81.29}

DISPLAY = {"avatarposer": "AvatarPoser", "agrol_mlp": "AGRoL-MLP", "agrol": "AGRoL", "han_sp": "HAN-SP",
           "han_ap": "HAN-AP", "had": "HAD", "pmr_only": "PMR", "amr_only": "AMR", "GT": "GT"}

#: Table 2: row -> (which components, MPJPE cm, Jitter 10² m/s³). Rows are our sweep's labels.
TABLE2_COLUMNS = ("mpjpe", "jitter")
TABLE2_COMPONENTS = ("LSM", "IFE", "TFP", "HMR")
TABLE2: dict[str, dict] = {
    "lsm": {"label": "LSM", "marks": "LSM", "mpjpe": 3.75, "jitter": 8.62},
    "lsm_ife": {"label": "LSM + IFE", "marks": "LSM IFE", "mpjpe": 3.42, "jitter": 14.75},
    "lsm_tfp": {"label": "LSM + TFP", "marks": "LSM TFP", "mpjpe": 3.59, "jitter": 5.88},
    "lsm_ife_tfp_sp": {"label": "LSM + IFE + TFP (SP)", "marks": "LSM IFE TFP", "mpjpe": 3.33, "jitter": 5.88},
    "lsm_ife_tfp_ap": {"label": "LSM + IFE + TFP (AP)", "marks": "LSM IFE TFP", "mpjpe": 3.30, "jitter": 8.51},
    "han_sp_wo_is": {"label": "HAN-SP (w/o IS)", "marks": "LSM IFE TFP HMR", "mpjpe": 3.48, "jitter": 6.66},
    "han_sp_w_is": {"label": "HAN-SP (w IS)", "marks": "LSM IFE TFP HMR", "mpjpe": 3.31, "jitter": 4.69},
    "han_ap_wo_is": {"label": "HAN-AP (w/o IS)", "marks": "LSM IFE TFP HMR", "mpjpe": 3.31, "jitter": 7.99},
    "han_ap_w_is": {"label": "HAN-AP (w IS)", "marks": "LSM IFE TFP HMR", "mpjpe": 3.18, "jitter": 7.35},
}

#: Table 3: sampler plan -> metrics.
TABLE34_COLUMNS = ("mpjre", "mpjpe", "mpjve", "jitter")
TABLE3: dict[str, dict] = {
    "pmr_only": {"label": "PMR", "marks": "PMR", **_row(2.40, 3.19, 17.48, 8.42, keys=TABLE34_COLUMNS)},
    "amr_only": {"label": "AMR", "marks": "AMR", **_row(2.32, 3.10, 16.50, 8.10, keys=TABLE34_COLUMNS)},
    "had": {"label": "HAD", "marks": "PMR AMR", **_row(2.29, 3.03, 15.45, 4.61, keys=TABLE34_COLUMNS)},
}

#: Table 4: (PMR share, R) -> metrics, in the paper's row order (its R = 8, 25 % row appears twice).
TABLE4: list[tuple[float, int, dict[str, float]]] = [
    (0.25, 8, _row(2.29, 3.03, 15.45, 4.61, keys=TABLE34_COLUMNS)),
    (0.50, 8, _row(2.29, 3.03, 15.49, 4.63, keys=TABLE34_COLUMNS)),
    (0.75, 8, _row(2.31, 3.08, 15.73, 4.66, keys=TABLE34_COLUMNS)),
    (0.25, 2, _row(2.58, 3.68, 17.22, 7.04, keys=TABLE34_COLUMNS)),
    (0.25, 5, _row(2.31, 3.07, 15.55, 4.61, keys=TABLE34_COLUMNS)),
    (0.25, 8, _row(2.29, 3.03, 15.45, 4.61, keys=TABLE34_COLUMNS)),
    (0.25, 10, _row(2.30, 3.04, 15.84, 7.19, keys=TABLE34_COLUMNS)),
    (0.25, 100, _row(2.33, 3.05, 16.48, 7.32, keys=TABLE34_COLUMNS)),
    (0.25, 1000, _row(2.36, 3.10, 16.58, 4.98, keys=TABLE34_COLUMNS)),
]

#: Table 5: (method, held-out AMASS dataset) -> metrics (Table 1's columns less the part jitters).
TABLE5_COLUMNS = ("mpjre", "mpjpe", "mpjve", "hand_pe", "upper_pe", "lower_pe", "root_pe", "jitter")
TABLE5: dict[tuple[str, str], dict[str, float]] = {
    ("agrol", "BMLrub"): _row(2.33, 2.99, 17.95, 1.07, 1.29, 5.45, 2.65, 7.25, keys=TABLE5_COLUMNS),
    ("agrol", "CMU"): _row(3.11, 4.71, 19.31, 1.67, 1.92, 8.73, 4.38, 7.45, keys=TABLE5_COLUMNS),
    ("agrol", "HDM05"): _row(2.96, 4.43, 20.92, 1.98, 1.84, 8.17, 3.87, 7.66, keys=TABLE5_COLUMNS),
    ("had", "BMLrub"): _row(2.04, 2.60, 15.49, 0.95, 1.11, 4.75, 2.26, 5.18, keys=TABLE5_COLUMNS),
    ("had", "CMU"): _row(2.67, 3.65, 15.39, 1.40, 1.57, 6.65, 3.37, 3.91, keys=TABLE5_COLUMNS),
    ("had", "HDM05"): _row(2.26, 3.06, 15.39, 1.40, 1.34, 5.54, 2.69, 3.40, keys=TABLE5_COLUMNS),
}
#: Our Table 5 fold labels that are the paper's folds (the AMASS sweep's), by the paper's name.
AMASS_FOLDS = {"BioMotionLab_NTroje": "BMLrub", "CMU": "CMU", "MPI_HDM05": "HDM05"}
