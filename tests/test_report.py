"""Report: the reports/eth_ucy.json shape, the five-scene mean (also per interaction subset), the
paper-style tables and the subset sections."""

import json
from dataclasses import replace
from pathlib import Path

import pytest

from potential_field.evaluation.report import ReportSettings, add_mean, markdown_table, report_stage, sampler_label

SCENES = ("eth", "hotel", "univ", "zara1", "zara2")
SUBSET_RULES = {"near_radius_m": 2.0, "approach_min_distance_m": 1.0, "closing_speed_mps": 0.2, "approach_radius_m": 1.0}
SETTINGS = ReportSettings(collision_radius_m=0.2, group_collision_radius_m=0.5, subsets=SUBSET_RULES, sdd_test_fraction=0.2)


def write_metrics(root: Path) -> None:
    for i, scene in enumerate(SCENES):
        values = {
            "cvm": {"ADE": 0.1 * (i + 1), "FDE": 0.2 * (i + 1), "collision_rate": 0.01 * i, "targets": 10 * (i + 1)},
            "cvm_s": {"minADE_20": 0.05 * (i + 1), "minFDE_20": 0.1, "targets": 10 * (i + 1)},
        }
        (root / "eth_ucy").mkdir(parents=True, exist_ok=True)
        (root / "eth_ucy" / f"{scene}.json").write_text(json.dumps(values))
    (root / "sdd").mkdir(parents=True, exist_ok=True)
    (root / "sdd" / "trajnet.json").write_text(json.dumps({"cvm": {"ADE": 19.7, "FDE": 40.0, "collision_rate": 0.0125, "targets": 5}}))


def test_report_json_shape_and_mean(tmp_path: Path) -> None:
    write_metrics(tmp_path / "metrics")
    report_stage(tmp_path / "metrics", tmp_path / "reports", {"eth_ucy": list(SCENES), "sdd": ["trajnet"]}, 20, "qmc", SETTINGS)
    report = json.loads((tmp_path / "reports" / "eth_ucy.json").read_text())
    assert set(report) == {"cvm", "cvm_s"}
    assert list(report["cvm"]) == [*SCENES, "mean"]
    assert report["cvm"]["mean"]["ADE"] == pytest.approx(0.3)  # (0.1 + ... + 0.5) / 5
    assert report["cvm"]["mean"]["targets"] == 150
    assert set(report["cvm_s"]["eth"]) == {"minADE_20", "minFDE_20", "targets"}  # no ADE for a sampler
    markdown = (tmp_path / "reports" / "eth_ucy.md").read_text()
    assert "| cvm | **0.0%**/–/– | **1.0%**/–/– | **2.0%**/–/– | **3.0%**/–/– | **4.0%**/–/– | **2.0%**/–/– |" in markdown
    assert "| Potential Field (paper) | 0.85/1.66 |" in markdown
    assert "| cvm | **0.10**/**0.20** |" in markdown  # best eth column
    sdd = json.loads((tmp_path / "reports" / "sdd.json").read_text())
    assert sdd == {"cvm": {"trajnet": {"ADE": 19.7, "FDE": 40.0, "collision_rate": 0.0125, "targets": 5}}}
    assert "| cvm | **19.70** | **40.00** | – | – | **1.2%** | – | – | 5 |" in (tmp_path / "reports" / "sdd.md").read_text()


def subset(i: int, targets: int) -> dict:
    return {"ADE": 0.1 * (i + 1), "FDE": 0.2, "minADE_20": 0.3, "minFDE_20": 0.4, "collision_rate": 0.01 * i,
            "collision_rate_group": 0.02 * i, "targets": targets}  # fmt: skip


def test_the_mean_of_the_subsets() -> None:
    """Per subset, each metric every scene has is averaged and the targets summed; a subset empty in one
    scene ({"targets": 0}) keeps only its count, one missing in a scene is left out."""
    scores = {"m": {s: {"ADE": 1.0, "targets": 10, "subsets": {"near_2m": subset(i, i + 1), "approaching": subset(i, 2)}}
                    for i, s in enumerate(SCENES)}}  # fmt: skip
    scores["m"]["hotel"]["subsets"]["approaching"] = {"targets": 0}
    scores["m"]["eth"]["subsets"]["only_here"] = {"ADE": 1.0, "targets": 1}
    mean = add_mean(scores, SCENES)["m"]["mean"]
    assert mean["subsets"]["near_2m"] == {"ADE": 0.3, "FDE": 0.2, "minADE_20": 0.3, "minFDE_20": 0.4, "collision_rate": 0.02,
                                          "collision_rate_group": 0.04, "targets": 15}  # fmt: skip
    assert mean["subsets"]["approaching"] == {"targets": 8}
    assert set(mean["subsets"]) == {"near_2m", "approaching"} and mean["ADE"] == 1.0 and mean["targets"] == 50


def test_the_interaction_subset_sections(tmp_path: Path) -> None:
    """ETH/UCY: per subset its target count and share per scene, and tables of ADE/FDE, minADE/minFDE and
    both collision rates; SDD: per fold and subset one small table."""
    write_metrics(tmp_path / "metrics")
    for i, scene in enumerate(SCENES):
        path = tmp_path / "metrics" / "eth_ucy" / f"{scene}.json"
        values = json.loads(path.read_text())
        values["cvm"]["subsets"] = {"near_2m": subset(i, 8 * (i + 1)), "approaching": subset(i, i + 1) if i else {"targets": 0}}
        path.write_text(json.dumps(values))
    sdd = {"cvm": {"ADE": 19.7, "targets": 5, "subsets": {"near_2m": {**subset(2, 4), "ADE": 21.0}, "approaching": {"targets": 0}}}}
    (tmp_path / "metrics" / "sdd" / "trajnet.json").write_text(json.dumps(sdd))
    report_stage(tmp_path / "metrics", tmp_path / "reports", {"eth_ucy": list(SCENES), "sdd": ["trajnet"]}, 20, "qmc", SETTINGS)
    markdown = (tmp_path / "reports" / "eth_ucy.md").read_text()
    section = markdown.split("## Interaction subsets", 1)[1]
    near, approaching = section.split("### `near_2m`", 1)[1].split("### `approaching`")
    assert "Targets: eth 8 (80 %), hotel 16 (80 %), univ 24 (80 %), zara1 32 (80 %), zara2 40 (80 %), all scenes 120 (80 %)." in near
    assert "| cvm | **0.10**/**0.20** | **0.20**/**0.20** | **0.30**/**0.20** | **0.40**/**0.20** | **0.50**/**0.20** | **0.30**/**0.20** |" in near
    assert "| method (minADE_20/minFDE_20, m) |" in near and "| cvm | **0.30**/**0.40** |" in near
    assert "| cvm | **0.0%**/**0.0%** | **1.0%**/**2.0%** | **2.0%**/**4.0%** | **3.0%**/**6.0%** | **4.0%**/**8.0%** | **2.0%**/**4.0%** |" in near
    assert "Targets: eth 0 (0 %), hotel 2 (10 %), univ 3 (10 %), zara1 4 (10 %), zara2 5 (10 %), all scenes 14 (9 %)." in approaching
    assert "| cvm | – | **0.20**/**0.20** |" in approaching  # no errors where the subset is empty; no mean either
    assert "0.2 m, `eval.collision_radius_m`, and 0.5 m, `eval.group_collision_radius_m`" in markdown
    sdd_markdown = (tmp_path / "reports" / "sdd.md").read_text()
    subsets = sdd_markdown.split("## Interaction subsets", 1)[1]
    assert "| method | ADE | FDE | minADE_20 | minFDE_20 | collision 0.2 m | collision 0.5 m | targets |" in subsets
    trajnet = subsets.split("### TrajNet split", 1)[1].split("### Paper protocol")[0]
    assert "| cvm | **21.00** | **0.20** | **0.30** | **0.40** | **2.0%** | **4.0%** | 4 |" in trajnet
    assert "| cvm | – | – | – | – | – | – | 0 |" in trajnet


def test_mean_needs_every_scene() -> None:
    scores = {"m": {"eth": {"ADE": 1.0, "targets": 1}, "hotel": {"ADE": 2.0, "targets": 1}}}
    assert "mean" not in add_mean(scores, SCENES)["m"]


def test_bold_marks_the_minimum_per_column() -> None:
    lines = markdown_table({"a": {"eth": {"ADE": 1.0, "FDE": 3.0}}, "b": {"eth": {"ADE": 2.0, "FDE": 2.0}}}, {}, ["eth"], ("ADE", "FDE"), "m")
    assert lines[2:] == ["| a | **1.00**/3.00 |", "| b | 2.00/**2.00** |"]


def test_a_benchmark_without_folds_still_gets_its_reports(tmp_path: Path) -> None:
    write_metrics(tmp_path / "metrics")
    report_stage(tmp_path / "metrics", tmp_path / "reports", {"eth_ucy": ["zara1"], "sdd": []}, 20, "qmc", SETTINGS)
    assert json.loads((tmp_path / "reports" / "sdd.json").read_text()) == {}
    assert "| method | ADE |" in (tmp_path / "reports" / "sdd.md").read_text()
    assert list(json.loads((tmp_path / "reports" / "eth_ucy.json").read_text())["cvm"]) == ["zara1"]


def test_sdd_paper_protocol_table_by_horizon(tmp_path: Path) -> None:
    write_metrics(tmp_path / "metrics")
    horizons = {f"{key}@{h}s": value * h for h in (1, 2, 3, 4) for key, value in (("ADE", 0.5), ("FDE", 1.0))}
    (tmp_path / "metrics" / "sdd" / "paper.json").write_text(json.dumps({
        "cvm": {"ADE": 2.0, "FDE": 4.0, "targets": 7, **horizons},
        "cvm_s": {"minADE_20": 1.0, "minFDE_20": 2.0, "minFDE_20@1s": 0.9, "minFDE_20@4s": 2.0, "targets": 7},
    }))  # fmt: skip
    report_stage(tmp_path / "metrics", tmp_path / "reports", {"eth_ucy": list(SCENES), "sdd": ["trajnet", "paper"]}, 20, "qmc", SETTINGS)
    markdown = (tmp_path / "reports" / "sdd.md").read_text()
    # ADE/FDE at 1, 2, 3, 4 s; our cvm beats every published single row here, so it is bold.
    assert "| cvm | **0.50**/**1.00** | **1.00**/**2.00** | **1.50**/**3.00** | **2.00**/**4.00** |" in markdown
    assert "| Potential Field (paper) | 0.73/1.16 | 1.55/2.89 | 2.51/5.25 | 3.70/8.10 |" in markdown
    assert "| cvm_s | –/**0.90** | – | – | –/**2.00** |" in markdown
    assert "| DESIRE (paper) | –/1.29 | –/2.35 | –/**3.47** | –/5.33 |" in markdown
    assert "Target agents: 7." in markdown
    assert "| cvm | **19.70** |" in markdown  # the TrajNet table still lists only its own fold


def test_the_samplers_have_their_own_tables(tmp_path: Path) -> None:
    """pf:<sampler> rows stay out of the methods' tables and fill the Samplers section (best-of-K, KDE NLL
    and calibration per scene; per fold on SDD), beside pf and cvm_s."""
    write_metrics(tmp_path / "metrics")
    rows = {"pf": {"ADE": 0.4, "minADE_20": 0.25, "minFDE_20": 0.45, "kde_nll": 0.3, "coverage_50": 0.55, "coverage_90": 0.88, "targets": 10},
            "pf:iid": {"minADE_20": 0.3, "minFDE_20": 0.5, "kde_nll": 0.4, "coverage_50": 0.5, "coverage_90": 0.86, "targets": 10}}  # fmt: skip
    for scene in SCENES:
        path = tmp_path / "metrics" / "eth_ucy" / f"{scene}.json"
        path.write_text(json.dumps({**json.loads(path.read_text()), **rows}))
    (tmp_path / "metrics" / "sdd" / "trajnet.json").write_text(json.dumps(rows))
    settings = replace(SETTINGS, calibrated_sampler="iid")
    headline = sampler_label({"name": "qmc", "social_force": True, "temperature": 0.9})
    report_stage(tmp_path / "metrics", tmp_path / "reports", {"eth_ucy": list(SCENES), "sdd": ["trajnet"]}, 20, headline, settings)
    markdown = (tmp_path / "reports" / "eth_ucy.md").read_text()
    before, samplers = markdown.split("## Samplers", 1)
    assert "pf:iid" not in before and "pf:iid" not in samplers.split("## Interaction subsets")[1]
    assert "(`sampler`: `qmc` at temperature 0.9, chosen for minADE/minFDE on the" in samplers
    assert "`pf:iid` is the sampler chosen for calibration (`calibrated_sampler`" in samplers
    assert "| pf:iid | 0.30/0.50 | 0.30/0.50 |" in samplers and "| pf | 0.25/0.45 |" in samplers  # cvm_s is best here
    assert "| method (KDE NLL/coverage_50/coverage_90 at 4.8 s, –) |" in samplers
    assert "| pf | **0.30**/0.55/0.88 |" in samplers and "| pf:iid | 0.40/0.50/0.86 |" in samplers  # no bold for calibration
    assert "pf:iid" in json.loads((tmp_path / "reports" / "eth_ucy.json").read_text())
    sdd = (tmp_path / "reports" / "sdd.md").read_text().split("## Samplers", 1)[1].split("## Interaction subsets")[0]
    assert "| method | minADE_20 | minFDE_20 | KDE NLL | coverage_50 | coverage_90 | targets |" in sdd
    assert "| pf:iid | 0.30 | 0.50 | 0.40 | 0.50 | 0.86 | 10 |" in sdd and "| pf | **0.25** | **0.45** | **0.30** | 0.55 | 0.88 | 10 |" in sdd


def test_a_sampler_label_names_what_tells_it_from_its_default() -> None:
    assert sampler_label({"name": "qmc", "social_force": True, "temperature": 0.85}) == "`qmc` at temperature 0.85"
    assert sampler_label({"name": "modes", "social_force": True, "spread": 0.0}) == "`modes` at spread 0"
    assert sampler_label({"name": "iid", "social_force": True}) == "`iid`"


def test_the_text_states_the_configured_values(tmp_path: Path) -> None:
    """Collision radii, subset thresholds and the paper protocol's split come from the settings (the
    params), not from literals: other values give other text, and none of the defaults is left."""
    write_metrics(tmp_path / "metrics")
    settings = ReportSettings(collision_radius_m=0.3, group_collision_radius_m=0.75, subsets={"near_radius_m": 2.5, "approach_min_distance_m": 1.5, "closing_speed_mps": 0.25, "approach_radius_m": 1.25}, sdd_test_fraction=0.25, sdd_videos=7)
    report_stage(tmp_path / "metrics", tmp_path / "reports", {"eth_ucy": list(SCENES), "sdd": ["trajnet"]}, 20, "qmc", settings)
    eth_ucy, sdd = ((tmp_path / "reports" / f"{name}.md").read_text() for name in ("eth_ucy", "sdd"))
    assert "same step: 0.3 m, `eval.collision_radius_m`, and 0.75 m, `eval.group_collision_radius_m`" in eth_ucy
    assert "collision rate at 0.3 m/0.75 m" in eth_ucy and "collision rate at 0.2 m" not in eth_ucy
    assert "- `near_2m`: a neighbour within 2.5 m (`eval.subsets.near_radius_m`)" in eth_ucy
    assert "at least 1.5 m away, closing in faster than 0.25 m/s, whose constant-velocity path comes within 1.25 m" in eth_ucy
    assert "| collision 0.3 m | collision 0.75 m |" in sdd and "0.5 m" not in sdd
    assert "a seeded random 3:1 train/test split by video" in sdd
    assert "the raw SDD annotations that are present (7 of the 60 videos):" in sdd and "23 of" not in sdd


def test_an_sdd_split_file_without_the_paper_fold_is_one_error(tmp_path: Path) -> None:
    from pipeline.report import paper_fold_videos
    from potential_field.errors import InputError

    path = tmp_path / "data/trajectories/sdd_raw_splits.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"trajnet": {"train": ["a"], "test": ["b"]}}))
    with pytest.raises(InputError, match=r"has no 'paper' fold, the SDD paper protocol's \(found 'trajnet'\): a damaged split file"):
        paper_fold_videos(path)
    path.write_text(json.dumps({"paper": {"train": ["a", "b"], "val": ["c"], "test": ["d"]}}))
    assert paper_fold_videos(path) == 4
