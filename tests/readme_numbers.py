"""Every number of the README's results, keyed to its source: report, method, scene, metric.

The README's result tables are rebuilt cell by cell from the reports and the paper's published numbers
(``potential_field.evaluation.paper_results``); each sentence of its results prose that carries a number
is rebuilt from its source and must appear verbatim. What is left of the results prose after removing
those sentences must hold no decimal and no percentage, so a number nobody keyed fails too.

The reports (and params.yaml, for the configured σ of CVM-S) are read as committed, ``git show
HEAD:reports/<name>.json``, when the repository is a git checkout: after ``make repro`` on another machine changes some last digits in the working tree,
``make test`` still checks the README against the reports it was written from. Outside a git checkout
(a source tarball) the working tree's reports are read. Seed-dependent sentences cite the training-seed
summary (reports/seeds.json, the seeds pipeline's), never a commit outside the repository.
"""

from __future__ import annotations

import functools
import json
import re
import statistics
import subprocess
from pathlib import Path
from typing import Any

import yaml

from potential_field.evaluation import paper_results

ETH_UCY_TITLES = {"method (ADE/FDE, m)": ("ADE", "FDE"), "method (minADE_20/minFDE_20, m)": ("minADE_20", "minFDE_20")}
ETH_UCY_COLUMNS = ["eth", "hotel", "univ", "zara1", "zara2", "mean"]
FIELDS_COLUMNS = {"eth": ("eth_ucy", "eth"), "hotel": ("eth_ucy", "hotel"), "univ": ("eth_ucy", "univ"),
                  "zara1": ("eth_ucy", "zara1"), "zara2": ("eth_ucy", "zara2"), "trajnet": ("sdd", "trajnet"),
                  "paper": ("sdd", "paper")}  # fmt: skip
TRANSFER_COLUMNS = {"eth → paper": "eth-to-paper", "trajnet → eth": "trajnet-to-eth", "→ hotel": "trajnet-to-hotel",
                    "→ univ": "trajnet-to-univ", "→ zara1": "trajnet-to-zara1", "→ zara2": "trajnet-to-zara2"}  # fmt: skip
SEEDS_COLUMNS = ["ADE", "FDE", "minADE_20", "minFDE_20"]  # the seed-spread table's columns (reports/seeds.json)
TABLE_TITLES = {*ETH_UCY_TITLES, "test scene", "transfer pair: ADE/FDE; minADE_20/minFDE_20"}
RESULT_NUMBER = re.compile(r"\d+(?:\.\d+)?\s?%|(?<![\w.])\d+\.\d+(?![\w])")  # a decimal or a percentage
NUMBER_WORDS = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six"}
VERDICT_WORDS = {"a": "lower on every seed", "b": "higher on every seed", "tie": "a tie: the sign differs between seeds"}


def is_git_checkout(root: Path) -> bool:
    """Whether ``root`` is the top of a git work tree (a clone or a worktree, not a tarball)."""
    try:
        top = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel"], capture_output=True,
                             text=True, check=False)  # fmt: skip
    except FileNotFoundError:  # no git installed: a tarball's reader
        return False
    return top.returncode == 0 and Path(top.stdout.strip()).resolve() == root.resolve()


def committed_text(root: Path, relative: str) -> str:
    """The file's text at HEAD in a git checkout, else the working tree's (see the module docstring)."""
    if not is_git_checkout(root):
        return (root / relative).read_text(encoding="utf-8")
    shown = subprocess.run(["git", "-C", str(root), "show", f"HEAD:{relative}"], capture_output=True, text=True,
                           check=False)  # fmt: skip
    assert shown.returncode == 0, f"{relative} is not committed: {shown.stderr.strip()}"
    return shown.stdout


class Sources:
    """The reports (as committed) of one repository root."""

    def __init__(self, root: Path) -> None:
        self.root = root

    @functools.cache  # noqa: B019 (one Sources per root, alive for the test session)
    def report(self, name: str) -> dict[str, Any]:
        """reports/<name>.json as committed."""
        return json.loads(committed_text(self.root, f"reports/{name}.json"))

    @functools.cache  # noqa: B019
    def params(self) -> dict[str, Any]:
        """params.yaml as committed, the configuration the reports were made with."""
        return yaml.safe_load(committed_text(self.root, "params.yaml"))


def results_section(readme: str) -> str:
    """The README from ``## Results`` to the next ``## `` heading."""
    start = readme.index("## Results")
    end = readme.index("\n## ", start + 1)
    return readme[start:end]


def split_tables(section: str) -> tuple[list[list[list[str]]], str]:
    """The section's tables (rows of cells, the ``|---|`` line dropped) and its prose, whitespace joined."""
    tables: list[list[list[str]]] = []
    prose: list[str] = []
    in_table = False
    for line in section.splitlines():
        if not line.startswith("|"):
            in_table = False
            prose.append(line)
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not in_table:
            tables.append([])
            in_table = True
        if not set("".join(cells)) <= {"-"}:
            tables[-1].append(cells)
    return tables, " ".join(" ".join(prose).split())


def pair(values: dict[str, float], first: str, second: str, digits: int = 2) -> str:
    return f"{values[first]:.{digits}f}/{values[second]:.{digits}f}"


@functools.cache
def eth_ucy_table_cells(sources: Sources, title: str) -> dict[str, list[str]]:
    """Row label -> the expected cells of one ETH/UCY table: paper rows, then the report's methods."""
    first, second = ETH_UCY_TITLES[title]
    report = sources.report("eth_ucy")
    expected = {label: [pair(scenes[c], first, second) for c in ETH_UCY_COLUMNS]
                for label, scenes in paper_results.ETH_UCY.items()
                if all(first in scenes.get(c, {}) for c in ETH_UCY_COLUMNS)}  # fmt: skip
    sigma = sources.params()["eval"]["cvm_s"]["heading_sigma_deg"]
    for method, scenes in report.items():
        label = f"{method} (σ = {sigma:g}°)" if method == "cvm_s" else method
        if all(isinstance(scenes.get(c), dict) and first in scenes[c] for c in ETH_UCY_COLUMNS):
            expected[label] = [pair(scenes[c], first, second) for c in ETH_UCY_COLUMNS]
    return expected


def seeds_title(sources: Sources) -> str:
    """The seed-spread table's title: its seeds, as reports/seeds.json holds them."""
    seeds = sources.report("seeds")["seeds"]
    return f"training seeds {', '.join(map(str, seeds[:-1]))} and {seeds[-1]}: fold mean ± sd (m)"


@functools.cache
def seeds_table_cells(sources: Sources) -> dict[str, list[str]]:
    """Row label -> the expected cells of the seed-spread table: each method's fold mean ± sd over the seeds."""
    methods = sources.report("seeds")["methods"]
    cell = lambda mean, key: f"{mean[key]['mean']:.3f} ± {mean[key]['sd']:.3f}" if key in mean else "–"  # noqa: E731
    return {method: [cell(entry["mean"], key) for key in SEEDS_COLUMNS] for method, entry in methods.items()}


@functools.cache
def fields_table_cells(sources: Sources) -> dict[str, list[str]]:
    """Row label -> the expected cells of the fields table (reports/fields.json), per FIELDS_COLUMNS."""
    fields = sources.report("fields")
    columns = [fields[dataset][scene] for dataset, scene in FIELDS_COLUMNS.values()]
    nominal = columns[0]["nominal"]
    coverage = f"true angles within 1σ/2σ of O ({100 * nominal['1sigma']:.0f}/{100 * nominal['2sigma']:.0f} %)"
    return {
        "walkability AUC of κ's P̂_I (0.5: none)": [f"{c['environment']['walkability_auc']['descent']:.2f}" for c in columns],
        "median angle error, O_I/O_X/O/cvm (°)": [
            "/".join(f"{c['angular_error_median_deg'][k]:.1f}" for k in ("O_I", "O_X", "O", "cvm")) for c in columns],
        coverage: [f"{100 * c['angle_coverage_1sigma']:.0f}/{100 * c['angle_coverage_2sigma']:.0f}" for c in columns],
    }  # fmt: skip


@functools.cache
def transfer_table_cells(sources: Sources) -> dict[str, list[str]]:
    """Row label -> the expected cells of the transfer table (reports/transfer.json), per TRANSFER_COLUMNS."""
    pairs = [sources.report("transfer")[key]["methods"] for key in TRANSFER_COLUMNS.values()]
    cell = lambda m, single, multi: f"{pair(m[single], 'ADE', 'FDE')}; {pair(m[multi], 'minADE_20', 'minFDE_20')}"  # noqa: E731
    return {
        "cvm; cvm_s": [cell(m, "cvm", "cvm_s") for m in pairs],
        "pf": [cell(m, "pf", "pf") for m in pairs],
        "pf_inertial": [cell(m, "pf_inertial", "pf_inertial") for m in pairs],
    }


def table_errors(table: list[list[str]], sources: Sources) -> list[str]:
    """Every cell of one README table against its source; the table is recognised by its header."""
    header, *rows = table
    title = header[0]
    if title in ETH_UCY_TITLES:
        columns, expected = ETH_UCY_COLUMNS, eth_ucy_table_cells(sources, title)
    elif title == "test scene":
        columns, expected = list(FIELDS_COLUMNS), fields_table_cells(sources)
    elif title.startswith("transfer pair"):
        columns, expected = list(TRANSFER_COLUMNS), transfer_table_cells(sources)
    elif title == seeds_title(sources):
        columns, expected = SEEDS_COLUMNS, seeds_table_cells(sources)
    else:
        return [f"README table {title!r}: no source keyed for it (tests/readme_numbers.py)"]
    if header[1:] != columns:
        return [f"README table {title!r}: columns {header[1:]} instead of {columns}"]
    errors = []
    for row in rows:
        if len(row) != len(columns) + 1:
            errors.append(f"README table {title!r}: row {row[0]!r} has {len(row) - 1} cells for {len(columns)} columns")
        elif row[0] not in expected:
            errors.append(f"README table {title!r}: row {row[0]!r} is no reported method or keyed row")
            continue
        for column, cell, want in zip(columns, row[1:], expected[row[0]], strict=True):
            if cell != want:
                errors.append(f"README table {title!r}, {row[0]} {column}: {cell} (source: {want})")
    if len(rows) < 3:
        errors.append(f"README table {title!r}: only {len(rows)} rows")
    return errors


def percent_change(new: float, old: float) -> float:
    return 100 * (new - old) / old


@functools.cache
def prose_claims(sources: Sources) -> list[str]:
    """The results prose's sentences that carry numbers, rebuilt from their sources."""
    eth, sdd, transfer = sources.report("eth_ucy"), sources.report("sdd"), sources.report("transfer")
    seeds = sources.report("seeds")
    approaching = lambda report, method, scene: report[method][scene]["subsets"]["approaching"]["ADE"]  # noqa: E731
    social = {scene: percent_change(approaching(eth, "pf", scene), approaching(eth, "pf_no_social", scene))
              for scene in paper_results.ETH_UCY_SCENES}  # fmt: skip
    sdd_social = [percent_change(approaching(sdd, "pf", p), approaching(sdd, "pf_no_social", p)) for p in ("trajnet", "paper")]
    signed = lambda v: f"{v:+.1f}".replace("-", "−")  # noqa: E731
    aimed = [scene for scene, v in [*social.items(), ("SDD TrajNet", sdd_social[0]), ("the paper protocol", sdd_social[1])] if v <= -5]
    reached = "nowhere" if not aimed else "everywhere" if len(aimed) == len(social) + 2 else f"on {names(aimed)} only"
    trajnet, paper = (lambda m: sdd[m]["trajnet"]), (lambda m: sdd[m]["paper"])
    paper_single = paper_results.SDD_PAPER_SINGLE["Potential Field (paper)"]["4 s"]
    paper_multi = paper_results.SDD_PAPER_MULTI["Potential Field (paper)"]["4 s"]
    scene_name = lambda key: "SDD" if key.split("-to-")[1] == "paper" else key.split("-to-")[1]  # noqa: E731
    beats_cvm = [scene_name(key) for key, v in transfer.items() if v["pf_beats_cvm"]]
    loses_cvm = [scene_name(key) for key, v in transfer.items() if not v["pf_beats_cvm"]]
    assert all(v["pf_beats_cvm_s"] for v in transfer.values()), "the transfer sentence's shape changed"
    params = sources.params()
    calibrated = params["calibrated_sampler"]
    horizon_s = params["windows"]["eth_ucy"]["pred_len"] * params["data"]["eth_ucy"]["seconds_per_step"]
    coverage = {scene: eth[f"pf:{calibrated}"][scene] for scene in paper_results.ETH_UCY_SCENES}
    within = {scene: abs(v["coverage_50"] - 0.5) <= 0.1 and abs(v["coverage_90"] - 0.9) <= 0.1 for scene, v in coverage.items()}
    calibrated_on = [scene for scene, ok in within.items() if ok]
    misses = [f"{scene} ({pair(coverage[scene], 'coverage_50', 'coverage_90')})" for scene, ok in within.items() if not ok]
    assert calibrated_on and misses, "the calibration sentence's shape changed"
    missed = ", ".join(misses[:-1]) + f" or {misses[-1]}" if len(misses) > 1 else misses[0]
    robustness = sources.report("robustness")
    factors = [f"{float(f):g}" for f in params["robustness"]["time_scales"]]
    gaps = [statistics.fmean(fold[f]["methods"]["pf"]["ADE"] - fold[f]["methods"]["cvm"]["ADE"] for fold in robustness.values()) for f in factors]
    assert gaps == sorted(gaps, reverse=True) and gaps[0] > 0 > gaps[-1], "the robustness sentence's shape changed"
    return [
        f"read at {names([f + '×' for f in factors])} the recorded speed, `pf − cvm` in mean ADE is"
        f" {names([f'{g:+.3f}'.replace('-', '−') for g in gaps])} m",
        f"the baselines run in the same evaluation on the same {eth['pf']['mean']['targets']:,} targets",
        *(f"`{name.replace(' - ', ' − ')}` in the mean single ADE is {gap['ADE']['mean']:+.3f} ± {gap['ADE']['sd']:.3f} m"
          f" ({VERDICT_WORDS[gap['ADE']['verdict']]})" for name, gap in seeds["compare"].items()),
        f"{eth['pf']['eth']['ADE']:.3f} m on eth with seed 0, {seeds['methods']['pf']['eth']['ADE']['mean']:.3f} ±"
        f" {seeds['methods']['pf']['eth']['ADE']['sd']:.3f} m over the seeds",
        f"({pair(eth['pf']['mean'], 'ADE', 'FDE', 3)} against {pair(eth['cvm']['mean'], 'ADE', 'FDE', 3)} m)",
        f"`pf`'s ADE differs from the retrained `pf_no_social`'s by {names([f'{signed(v)} % on {s}' for s, v in social.items()])},"
        f" and by {signed(sdd_social[0])} % and {signed(sdd_social[1])} % on SDD TrajNet and the paper protocol; the 5 % gain"
        f" aimed for is reached {reached}",
        f"the headline `{params['sampler']['name']}` (the model's {params['model']['modes']['count']} learned modes, fine-tuned"
        f" winner-takes-all) takes the mean best of 20 from {pair(eth['pf:iid']['mean'], 'minADE_20', 'minFDE_20', 3)} (`iid`) and"
        f" {pair(eth['pf:qmc_narrow']['mean'], 'minADE_20', 'minFDE_20', 3)} (`qmc` at {params['samplers']['qmc_narrow']['temperature']:g})"
        f" to {pair(eth['pf']['mean'], 'minADE_20', 'minFDE_20', 3)} m and the KDE NLL from {eth['pf:iid']['mean']['kde_nll']:.2f} (`iid`)"
        f" and {eth['pf:qmc_narrow']['mean']['kde_nll']:.2f} to {eth['pf']['mean']['kde_nll']:.2f}; `qmc`'s noise takes CVM-S from"
        f" {pair(eth['cvm_s']['mean'], 'minADE_20', 'minFDE_20', 3)} to {pair(eth['cvm_s:qmc_narrow']['mean'], 'minADE_20', 'minFDE_20', 3)} m",
        f"For calibration, `{calibrated}`: its coverage_50/coverage_90 at {horizon_s:g} s is within 10 points of 0.50/0.90"
        f" on {names(calibrated_on)}, not on {missed}.",
        f"single ADE/FDE: pf {pair(trajnet('pf'), 'ADE', 'FDE')}, cvm {pair(trajnet('cvm'), 'ADE', 'FDE')}; best of 20:"
        f" pf {pair(trajnet('pf'), 'minADE_20', 'minFDE_20')} (`iid` {pair(trajnet('pf:iid'), 'minADE_20', 'minFDE_20')}),"
        f" cvm_s {pair(trajnet('cvm_s'), 'minADE_20', 'minFDE_20')}.",
        f"at 4 s): single pf {pair(paper('pf'), 'ADE@4s', 'FDE@4s')}, cvm {pair(paper('cvm'), 'ADE@4s', 'FDE@4s')}, paper"
        f" {pair(paper_single, 'ADE', 'FDE')}; best of 20 pf {pair(paper('pf'), 'minADE_20', 'minFDE_20')}, cvm_s"
        f" {pair(paper('cvm_s'), 'minADE_20', 'minFDE_20')}, paper –/{paper_multi['minFDE_20']:.2f}",
        f"Best of 20, `pf` beats CVM-S on all {NUMBER_WORDS[len(transfer)]} pairs; its single prediction beats constant"
        f" velocity on {names(beats_cvm)} but not on {names(loses_cvm)}",
    ]


def names(items: list[str]) -> str:
    """``a, b and c``."""
    return ", ".join(items[:-1]) + f" and {items[-1]}" if len(items) > 1 else items[0]


def readme_number_errors(readme: str, sources: Sources) -> list[str]:
    """What in the README's results differs from its sources, or carries a number keyed to none."""
    tables, prose = split_tables(results_section(readme))
    errors = [error for table in tables for error in table_errors(table, sources)]
    titles = {table[0][0] for table in tables}
    errors += [f"README results lack the table {title!r}" for title in sorted((TABLE_TITLES | {seeds_title(sources)}) - titles)]
    for claim in prose_claims(sources):
        if claim not in prose:
            errors.append(f"README results prose lacks (from its sources): {claim!r}")
        prose = prose.replace(claim, " ")
    errors += [f"README results prose: {n!r} is keyed to no source (tests/readme_numbers.py)"
               for n in RESULT_NUMBER.findall(prose)]  # fmt: skip
    return errors


def bump_digit(text: str, index: int) -> str:
    """``text`` with the digit at ``index`` changed (9 -> 8, any other d -> d + 1)."""
    digit = int(text[index])
    return text[:index] + str(digit - 1 if digit == 9 else digit + 1) + text[index + 1 :]

