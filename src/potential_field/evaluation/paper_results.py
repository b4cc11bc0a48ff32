"""Published numbers of the Potential Field paper (Su et al., ECCV 2020, Table 1 and Table 2), for
side-by-side comparison in the reports. ETH/UCY in meters (Social-GAN leave-one-out, 8 + 12 steps);
SDD in pixels at 1/5 resolution under the paper's own protocol (8 observed + 10 predicted steps),
which is *not* the TrajNet protocol of our SDD table.
"""

from __future__ import annotations

ETH_UCY_SCENES = ("eth", "hotel", "univ", "zara1", "zara2")

# method -> scene -> metric; "mean" is the paper's average of the five scenes.
ETH_UCY: dict[str, dict[str, dict[str, float]]] = {
    "Potential Field (paper)": {
        "eth": {"ADE": 0.85, "FDE": 1.66, "minADE_20": 0.79, "minFDE_20": 1.49},
        "hotel": {"ADE": 0.22, "FDE": 0.42, "minADE_20": 0.22, "minFDE_20": 0.38},
        "univ": {"ADE": 0.64, "FDE": 1.37, "minADE_20": 0.58, "minFDE_20": 1.19},
        "zara1": {"ADE": 0.44, "FDE": 0.97, "minADE_20": 0.36, "minFDE_20": 0.75},
        "zara2": {"ADE": 0.36, "FDE": 0.73, "minADE_20": 0.31, "minFDE_20": 0.63},
        "mean": {"ADE": 0.50, "FDE": 1.03, "minADE_20": 0.45, "minFDE_20": 0.89},
    },
    "Potential Field w/o social (paper)": {
        "mean": {"ADE": 0.57, "FDE": 1.20},
    },
}

# Paper protocol on SDD (Table 2): errors at 1, 2, 3, 4 s in pixels at 1/5 resolution, 60 videos.
SDD_HORIZONS = ("1 s", "2 s", "3 s", "4 s")
SDD_VIDEOS = 60  # the Stanford Drone Dataset's videos (Robicquet et al., ECCV 2016), all of which the paper's rows use


def _per_horizon(metric_values: dict[str, list[float]]) -> dict[str, dict[str, float]]:
    return {h: {m: v[i] for m, v in metric_values.items()} for i, h in enumerate(SDD_HORIZONS)}


# Single prediction: ADE/FDE (some rows report FDE only).
SDD_PAPER_SINGLE: dict[str, dict[str, dict[str, float]]] = {
    "Linear (paper)": _per_horizon({"FDE": [2.58, 5.37, 8.74, 12.54]}),
    "S-LSTM (paper)": _per_horizon({"ADE": [1.93, 3.24, 4.89, 6.97], "FDE": [3.38, 5.33, 9.58, 14.57]}),
    "DESIRE (paper)": _per_horizon({"FDE": [2.00, 4.41, 7.18, 10.23]}),
    "Gated-RN (paper)": _per_horizon({"ADE": [1.71, 2.57, 3.52, 4.60], "FDE": [2.23, 3.95, 6.13, 8.79]}),
    "Potential Field inertial (paper)": _per_horizon({"ADE": [0.91, 1.81, 2.84, 4.08], "FDE": [1.39, 3.29, 5.75, 8.61]}),
    "Potential Field inertial + env (paper)": _per_horizon({"ADE": [0.74, 1.57, 2.56, 3.77], "FDE": [1.17, 2.95, 5.36, 8.28]}),
    "Potential Field (paper)": _per_horizon({"ADE": [0.73, 1.55, 2.51, 3.70], "FDE": [1.16, 2.89, 5.25, 8.10]}),
}

# Multi prediction, K = 20: the paper reports the best-of-K FDE only.
SDD_PAPER_MULTI: dict[str, dict[str, dict[str, float]]] = {
    "CVAE (paper)": _per_horizon({"minFDE_20": [1.84, 3.93, 6.47, 9.65]}),
    "DESIRE (paper)": _per_horizon({"minFDE_20": [1.29, 2.35, 3.47, 5.33]}),
    "Potential Field (paper)": _per_horizon({"minFDE_20": [1.10, 2.33, 3.62, 4.92]}),
}
