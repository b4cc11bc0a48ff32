"""The documents stay honest: their commands name real things, their links resolve, their numbers are the reports'.

Commands in fenced ``bash`` blocks are parsed, not run: each must name an existing Make target, file,
module, console script, CLI option or config key. A command this test cannot check fails, so a new
kind of command in a document needs a rule here.
"""

from __future__ import annotations

import json
import re
import shlex
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted([ROOT / "README.md", ROOT / "BENCHMARKS.md", ROOT / "RELIABILITY.md", *(ROOT / "docs").glob("*.md")])
FENCE = re.compile(r"^```(\w*)\s*$")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
DVC_SUBCOMMANDS = {("exp", "run"), ("exp", "show"), ("metrics", "diff"), ("metrics", "show"), ("queue", "start"),
                   ("repro",), ("status",), ("plots", "show")}  # fmt: skip
NON_RESULT_NUMBERS = {"3.11", "3.18", "3.0"}  # Python 3.11, MLflow 3.18, the SDD license CC BY-NC-SA 3.0


def bash_commands(path: Path) -> Iterator[str]:
    """Every command line of the fenced ``bash`` blocks, continuation lines joined, comments dropped."""
    language, pending = None, ""
    for line in path.read_text(encoding="utf-8").splitlines():
        fence = FENCE.match(line.strip())
        if fence:
            language = None if language is not None else fence.group(1)
            continue
        if language != "bash":
            continue
        code = line.split(" #", 1)[0].rstrip() if not line.lstrip().startswith("#") else ""
        if code.endswith("\\"):
            pending += code[:-1] + " "
            continue
        if (pending + code).strip():
            yield (pending + code).strip()
        pending = ""


def make_targets() -> set[str]:
    return set(re.findall(r"^([A-Za-z][\w-]*):", (ROOT / "Makefile").read_text(), flags=re.M))


def params_has(dotted: str) -> bool:
    node = yaml.safe_load((ROOT / "params.yaml").read_text())
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def module_file(module: str) -> Path | None:
    """The source file of a project module given to ``python -m``."""
    parts = module.split(".")
    for base in (ROOT, ROOT / "src"):
        for candidate in (base.joinpath(*parts).with_suffix(".py"), base.joinpath(*parts, "__main__.py")):
            if candidate.is_file():
                return candidate
    return None


def check_options(tokens: list[str], source: str, what: str) -> None:
    """Every ``--option`` in ``tokens`` is declared in ``source`` (argparse's add_argument, Hydra's own flags)."""
    for token in tokens:
        if token == "--":
            break
        if token.startswith("--"):
            option = token.split("=", 1)[0]
            assert f'"{option}"' in source or option == "--multirun", f"{what}: no option {option}"


def check_hydra_overrides(tokens: list[str], what: str) -> None:
    """``group=a,b`` names files of conf/<group>/, ``key=value`` a key of the sweep config or params.yaml."""
    sweep_keys = yaml.safe_load((ROOT / "conf" / "sweep.yaml").read_text())
    for token in (t for t in tokens if "=" in t and not t.startswith("-")):
        key, values = token.split("=", 1)
        if key.startswith("hydra"):
            continue
        if (ROOT / "conf" / key).is_dir():
            for value in values.split(","):
                assert (ROOT / "conf" / key / f"{value}.yaml").is_file(), f"{what}: no config conf/{key}/{value}.yaml"
        else:
            assert key in sweep_keys or params_has(key), f"{what}: no config key {key}"


def check_python(tokens: list[str], what: str) -> None:
    if tokens[0] == "-m":
        source_file = module_file(tokens[1])
        assert source_file is not None, f"{what}: no module {tokens[1]}"
        rest = tokens[2:]
    else:
        source_file = ROOT / tokens[0]
        assert source_file.is_file(), f"{what}: no file {tokens[0]}"
        rest = tokens[1:]
    source = source_file.read_text(encoding="utf-8")
    check_options(rest, source, what)
    if "@hydra.main" in source:
        check_hydra_overrides(rest, what)
    if "--" in rest:
        check_command(rest[rest.index("--") + 1 :], what)


def check_dvc(tokens: list[str], what: str) -> None:
    subcommand = tuple(t for t in tokens[:2] if not t.startswith("-"))
    assert any(subcommand[: len(known)] == known for known in DVC_SUBCOMMANDS), f"{what}: unknown dvc command"
    for flag, value in zip(tokens, tokens[1:], strict=False):
        if flag == "-S":
            key, _ = value.split("=", 1)
            assert (ROOT / "conf" / key).is_dir() or params_has(key), f"{what}: no params key {key}"


def check_command(tokens: list[str], what: str) -> None:
    """One command line: its program and what it names exist."""
    while tokens and re.match(r"^[A-Z_]+=", tokens[0]):  # environment assignments
        tokens = tokens[1:]
    program, args = tokens[0], tokens[1:]
    name = Path(program).name
    if program.startswith(".venv/bin/"):
        assert name in {"python", "potential-field", "mlflow", "dvc", "torchrun"}, f"{what}: unknown program {program}"
    if name == "make":
        for target in (a for a in args if not a.startswith("-") and "=" not in a):
            assert target in make_targets(), f"{what}: no Make target {target}"
    elif name == "python":
        check_python(args, what)
    elif name == "dvc":
        check_dvc(args, what)
    elif name == "potential-field":
        from potential_field.cli import _parser

        commands = _parser()._subparsers._group_actions[0].choices  # type: ignore[union-attr]
        assert args[0] in commands, f"{what}: no subcommand {args[0]}"
        declared = {s for action in commands[args[0]]._actions for s in action.option_strings}
        for option in (a.split("=", 1)[0] for a in args[1:] if a.startswith("--")):
            assert option in declared, f"{what}: potential-field {args[0]} has no option {option}"
    elif name == "mlflow":
        assert args and args[0] in {"ui", "server"}, f"{what}: unexpected mlflow command"
    elif name == "torchrun":  # its own options, then the module every rank runs
        assert "-m" in args, f"{what}: torchrun without -m <module>"
        check_python(args[args.index("-m") :], what)
    elif name == "srun":  # SLURM's task launcher: its own options, then every task's command
        while args and args[0].startswith("-"):
            args = args[1:]
        check_command(args, what)
    elif name == "export":
        assert args and all(re.match(r"^[A-Z_]+=", a) for a in args), f"{what}: export without NAME=value"
    else:
        pytest.fail(f"{what}: this test cannot check the program {program!r}; add a rule")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_bash_commands_name_real_things(doc: Path) -> None:
    for command in bash_commands(doc):
        check_command(shlex.split(command), f"{doc.name}: {command!r}")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(doc: Path) -> None:
    for target in LINK.findall(doc.read_text(encoding="utf-8")):
        if re.match(r"^(https?:|mailto:|#)", target):
            continue
        assert (doc.parent / target.split("#", 1)[0]).exists(), f"{doc.name}: broken link {target}"


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_relative_time_words(doc: Path) -> None:
    text = doc.read_text(encoding="utf-8").lower()
    for phrase in ("this round", "previous round", "last round"):
        assert phrase not in text, f"{doc.name} says {phrase!r}: date the entry instead"


def readme_tables() -> dict[str, list[list[str]]]:
    """The README's result tables by their first header cell's metric pair, rows as cell lists."""
    tables: dict[str, list[list[str]]] = {}
    current: list[list[str]] | None = None
    for line in (ROOT / "README.md").read_text(encoding="utf-8").splitlines():
        if not line.startswith("|"):
            current = None
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        if current is None:
            match = re.search(r"\(([\w/]+), m\)", cells[0])
            current = tables.setdefault(match.group(1) if match else cells[0], [])
            current.append(cells)
        elif not set(cells[0]) <= {"-"}:
            current.append(cells)
    return tables


def test_readme_results_equal_the_report() -> None:
    """Every method row of the README's ETH/UCY tables is reports/eth_ucy.json at two decimals."""
    report = json.loads((ROOT / "reports" / "eth_ucy.json").read_text())
    tables = readme_tables()
    checked = 0
    for metrics in ("ADE/FDE", "minADE_20/minFDE_20"):
        header, *rows = tables[metrics]
        first, second = metrics.split("/")
        for row in rows:
            method = row[0].split()[0]
            if method not in report:
                assert "(paper)" in row[0], f"README row {row[0]!r} is neither a reported method nor a paper row"
                continue
            for scene, cell in zip(header[1:], row[1:], strict=True):
                values = report[method][scene]
                assert cell == f"{values[first]:.2f}/{values[second]:.2f}", f"README {method} {scene} {metrics}: {cell}"
                checked += 1
    assert checked >= 9 * 6  # 5 single and 4 best-of-20 method rows, 6 columns each


def test_readme_numbers_come_from_committed_records() -> None:
    """Each decimal number in the README appears in a committed report, BENCHMARKS.md or the lab notebook."""
    sources = "\n".join(p.read_text(encoding="utf-8") for p in [*(ROOT / "reports").glob("*.md"), ROOT / "BENCHMARKS.md",
                                                                ROOT / "docs" / "experiments.md"])  # fmt: skip
    reported: set[str] = set()

    def collect(node: object) -> None:
        if isinstance(node, dict):
            for value in node.values():
                collect(value)
        elif isinstance(node, float):
            reported.update({f"{node:.2f}", f"{node:.3f}"})

    for report in (ROOT / "reports").glob("*.json"):
        collect(json.loads(report.read_text()))
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for number in set(re.findall(r"(?<![\w.])\d+\.\d+(?![\w.])", readme)) - NON_RESULT_NUMBERS:
        assert number in reported or re.search(rf"(?<![\d.]){re.escape(number)}(?![\d])", sources), (
            f"README number {number} is in no committed report, BENCHMARKS.md or docs/experiments.md"
        )


def test_readme_is_short() -> None:
    assert len((ROOT / "README.md").read_text(encoding="utf-8").splitlines()) <= 200
