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

# Paper protocol on SDD: errors at 1, 2, 3, 4 s, pixels at 1/5 resolution.
SDD_PAPER_PROTOCOL: dict[str, dict[str, list[float]]] = {
    "Potential Field (paper), single": {"ADE": [0.73, 1.55, 2.51, 3.70], "FDE": [1.16, 2.89, 5.25, 8.10]},
    "Potential Field (paper), K=20": {"FDE": [1.10, 2.33, 3.62, 4.92]},
}
