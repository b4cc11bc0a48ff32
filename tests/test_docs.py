"""The documents stay honest: their commands name real things, their links resolve, their numbers are the reports'.

Commands in fenced ``bash`` blocks are parsed, not run: each must name an existing Make target, file,
module, console script, CLI option or config key. A command this test cannot check fails, so a new
kind of command in a document needs a rule here. The README's result numbers are checked against the
reports as committed at HEAD (the working tree's outside a git checkout; tests/readme_numbers.py).
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml

from readme_numbers import RESULT_NUMBER, Sources, bump_digit, readme_number_errors, results_section

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted([ROOT / "README.md", ROOT / "BENCHMARKS.md", ROOT / "RELIABILITY.md", *(ROOT / "docs").glob("*.md")])
FENCE = re.compile(r"^```(\w*)\s*$")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
DVC_SUBCOMMANDS = {("exp", "run"), ("exp", "show"), ("metrics", "diff"), ("metrics", "show"), ("queue", "start"),
                   ("repro",), ("status",), ("plots", "show")}  # fmt: skip
NON_RESULT_NUMBERS = {"3.11", "3.18", "3.0", "0.4"}  # Python 3.11, MLflow 3.18, CC BY-NC-SA 3.0, the 0.4-s step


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
        assert args and args[0] in {"ui", "server", "models"}, f"{what}: unexpected mlflow command"
        if args[0] == "models":  # `mlflow models serve` (docs/mlflow.md): its options as MLflow declares them
            from mlflow.models.cli import commands as models_commands

            assert args[1:2] == ["serve"], f"{what}: mlflow models {args[1:2]}"
            declared = {option for param in models_commands.commands["serve"].params for option in param.opts}
            for option in (a for a in args[2:] if a.startswith("-")):
                assert option in declared, f"{what}: mlflow models serve has no option {option}"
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


def test_readme_results_are_keyed_to_their_sources() -> None:
    """Every table cell and prose number of the README's results equals its source (tests/readme_numbers.py)."""
    assert readme_number_errors(README.read_text(encoding="utf-8"), Sources(ROOT)) == []


def test_readme_has_no_result_numbers_outside_its_results() -> None:
    """Decimals elsewhere in the README are versions, not results, so they need no source."""
    readme = README.read_text(encoding="utf-8")
    rest = readme.replace(results_section(readme), "")
    assert set(re.findall(r"(?<![\w.])\d+\.\d+(?![\w.])", rest)) <= NON_RESULT_NUMBERS


def result_digits(readme: str) -> list[int]:
    """The index of every digit of the results that belongs to a decimal, a percentage or a table cell."""
    start = readme.index(results_section(readme))
    section = readme[start : start + len(results_section(readme))]
    spans = [m.span() for m in RESULT_NUMBER.finditer(section)]
    spans += [m.span() for m in re.finditer(r"^\|.*$", section, flags=re.M)]
    return sorted({start + i for a, b in spans for i in range(a, b) if section[i].isdigit()})


def test_changing_any_result_digit_fails_the_check() -> None:
    """One digit changed in a table cell, a prose number or a percentage is caught, wherever it is."""
    readme, sources = README.read_text(encoding="utf-8"), Sources(ROOT)
    digits = result_digits(readme)
    assert len(digits) > 500
    missed = [readme[i - 20 : i + 5] for i in digits if not readme_number_errors(bump_digit(readme, i), sources)]
    assert missed == []


def test_a_changed_table_cell_and_prose_number_are_named() -> None:
    readme, sources = README.read_text(encoding="utf-8"), Sources(ROOT)
    eth = re.search(r"^\| pf \| (\d\.\d\d)/(\d\.\d)(\d) \|", readme, re.M)  # the first pf row: single ADE/FDE, eth
    assert eth, "the README has no single-prediction row of pf"
    changed_fde = f"{eth[2]}{(int(eth[3]) + 1) % 10}"
    errors = readme_number_errors(readme.replace(eth[0], f"| pf | {eth[1]}/{changed_fde} |", 1), sources)
    assert errors == [f"README table 'method (ADE/FDE, m)', pf eth: {eth[1]}/{changed_fde} (source: {eth[1]}/{eth[2]}{eth[3]})"]
    prose = re.search(r"single ADE/FDE: pf (\d+\.\d+)/(\d+\.\d)(\d)", readme)
    assert prose, "the README has no SDD TrajNet sentence"
    changed = f"{prose[2]}{(int(prose[3]) + 1) % 10}"
    errors = readme_number_errors(readme.replace(prose[0], f"single ADE/FDE: pf {prose[1]}/{changed}", 1), sources)
    assert errors[0].startswith(f"README results prose lacks (from its sources): '{prose[0]}, cvm")
    assert f"README results prose: '{changed}' is keyed to no source (tests/readme_numbers.py)" in errors


def git(cwd: Path, *args: str) -> None:
    subprocess.run(["git", "-C", str(cwd), *args], check=True, capture_output=True)


def test_readme_check_reads_the_committed_reports(tmp_path: Path) -> None:
    """In a git checkout a report changed but not committed (``make repro`` elsewhere) leaves the check on
    HEAD's; the same files outside git are read from the working tree."""
    reports = [f"reports/{p.name}" for p in (ROOT / "reports").glob("*.json")]
    for relative in ["README.md", "params.yaml", "docs/experiments.md", *reports]:
        (tmp_path / relative).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / relative, tmp_path / relative)
    tarball = tmp_path.with_name(tmp_path.name + "_tarball")
    shutil.copytree(tmp_path, tarball)
    git(tmp_path, "init", "-q")
    git(tmp_path, "add", ".")
    git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false", "commit", "-q", "-m", "reports")
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for root in (tmp_path, tarball):
        report = json.loads((root / "reports" / "eth_ucy.json").read_text())
        eth = dict(report["pf"]["eth"])
        report["pf"]["eth"]["ADE"] += 0.01  # the README's pf eth cell moves by 0.01 in its ADE
        (root / "reports" / "eth_ucy.json").write_text(json.dumps(report))
    assert readme_number_errors(readme, Sources(tmp_path)) == []
    changed = f"README table 'method (ADE/FDE, m)', pf eth: {eth['ADE']:.2f}/{eth['FDE']:.2f} (source: {eth['ADE'] + 0.01:.2f}/{eth['FDE']:.2f})"
    assert changed in readme_number_errors(readme, Sources(tarball))


def test_readme_is_short() -> None:
    assert len((ROOT / "README.md").read_text(encoding="utf-8").splitlines()) <= 200


TEST_REFERENCE = re.compile(r"(?<![\w/])(?:tests/)?((?:test_\w+|conftest|tiny_dvc|synthetic)\.py)(?:::(\w+))?")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_cited_tests_exist(doc: Path) -> None:
    """Each ``tests/<file>.py`` or ``<file>.py::<name>`` a document cites is a file of tests/ defining ``name``."""
    wrong = []
    for file, name in TEST_REFERENCE.findall(doc.read_text(encoding="utf-8")):
        source = ROOT / "tests" / file
        if not source.is_file():
            wrong.append(f"{file} (no such file in tests/)")
        elif name and not re.search(rf"^\s*(?:def|class) {name}\b", source.read_text(encoding="utf-8"), flags=re.M):
            wrong.append(f"{file}::{name} (not defined there)")
    assert wrong == [], f"{doc.name} cites tests that do not exist: {wrong}"
