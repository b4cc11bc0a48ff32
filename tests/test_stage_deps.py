"""Every DVC stage declares the code it runs: the stage script and every module it imports.

A module missing from a stage's ``deps`` is a silent reproducibility hole: editing it would change
the stage's output without DVC rerunning the stage. ``dvc.yaml`` is generated from
``pipeline/stages.yaml`` by `pipeline.dvc_yaml`, which reads the imports statically (``ast``) and
follows them through the ``potential_field`` and ``pipeline`` packages, functions' local imports included.
"""

import re
from pathlib import Path

import pytest
import yaml

from pipeline import dvc_yaml
from pipeline.dvc_yaml import code_closure, runs_code

ROOT = dvc_yaml.ROOT


MAIN_SPEC = ROOT / "pipeline" / "stages.yaml"


def stages() -> list[tuple[str, str, list[str]]]:
    """(stage name, entry module, literal deps) of every stage of dvc.yaml and seeds/dvc.yaml (named ``seeds:<stage>``)."""
    found = []
    for target in dvc_yaml.SPECS.values():
        prefix = "" if target == ROOT / "dvc.yaml" else "seeds:"
        for name, stage in yaml.safe_load(target.read_text())["stages"].items():
            body = stage.get("do", stage)
            match = re.match(r"python -m ([\w.]+)", body["cmd"])
            if match:
                found.append((prefix + name, match.group(1), [d for d in body.get("deps", []) if "${" not in str(d)]))
    return found


@pytest.mark.parametrize(("stage", "entry", "deps"), stages(), ids=[s[0] for s in stages()])
def test_stage_deps_cover_imported_code(stage: str, entry: str, deps: list[str]) -> None:
    covered = [(ROOT / d).resolve() for d in deps]
    missing = sorted(
        str(path.relative_to(ROOT))
        for path in code_closure(entry)
        if runs_code(path)
        if not any(path == dep or dep in path.parents for dep in covered)
    )
    assert not missing, f"stage {stage} runs code it does not declare in dvc.yaml deps: {missing}"


@pytest.mark.parametrize("spec", sorted(dvc_yaml.SPECS), ids=lambda p: p.name)
def test_committed_dvc_yaml_is_what_the_spec_generates(spec: Path) -> None:
    target, name = dvc_yaml.SPECS[spec], spec.relative_to(ROOT).as_posix()
    assert target.read_text() == dvc_yaml.generate(spec.read_text(), spec_name=name), (
        f"{target.relative_to(ROOT)} is stale: run `python -m pipeline.dvc_yaml`"
    )
    assert dvc_yaml.HEADER.format(spec=name) == target.read_text().splitlines(keepends=True)[0]


def tiny_packages(root: Path, init: str) -> dict[str, Path]:
    """A ``pipeline`` package (``__init__`` holding ``init``, stage ``pipeline.go``) and a library ``lib``."""
    (root / "pipeline").mkdir()
    (root / "lib" / "sub").mkdir(parents=True)
    (root / "pipeline" / "__init__.py").write_text(init)
    (root / "pipeline" / "go.py").write_text("from lib.sub import used\n\ndef main():\n    import lib.late\n")
    (root / "lib" / "__init__.py").write_text('"""Only a docstring."""\n')
    (root / "lib" / "sub" / "__init__.py").write_text("from .used import thing\n")
    for name in ("sub/used.py", "late.py", "early.py", "unused.py"):
        (root / "lib" / name).write_text("thing = 1\n")
    return {"pipeline": root / "pipeline", "lib": root / "lib"}


SPEC = """\
# a comment that stays
stages:
  go:
    cmd: python -m pipeline.go
    deps:
      - data/in  # the input
    outs:
      - out
"""


def test_the_generator_follows_relative_local_and_package_imports(tmp_path: Path) -> None:
    """Relative, function-local and ``pipeline/__init__.py``'s imports count; docstring-only markers and
    modules nobody imports do not."""
    packages = tiny_packages(tmp_path, '"""Stages."""\nimport lib.early\n')
    text = dvc_yaml.generate(SPEC, tmp_path, packages)
    assert text == dvc_yaml.HEADER.format(spec="pipeline/stages.yaml") + SPEC.replace(
        "      - data/in  # the input\n",
        "      - data/in  # the input\n"
        f"      {dvc_yaml.CODE_COMMENT}\n"
        "      - lib/early.py\n      - lib/late.py\n      - lib/sub/__init__.py\n      - lib/sub/used.py\n"
        "      - pipeline/__init__.py\n      - pipeline/go.py\n",
    )
    assert yaml.safe_load(text)["stages"]["go"]["deps"][0] == "data/in"


def test_the_generator_refuses_a_stage_without_deps_or_module(tmp_path: Path) -> None:
    packages = tiny_packages(tmp_path, "")
    with pytest.raises(ValueError, match="without a deps: list: go"):
        dvc_yaml.generate(SPEC.replace("    deps:\n      - data/in  # the input\n", ""), tmp_path, packages)
    with pytest.raises(ValueError, match="stage go: cmd must start"):
        dvc_yaml.generate(SPEC.replace("python -m pipeline.go", "echo go"), tmp_path, packages)


LOGGING_NOTHING = ["ingest", "windows", "label", "neighbours", "patches", "figures", "training_curves", "prediction_figures", "social_figure", "report"]


@pytest.mark.parametrize("stage", LOGGING_NOTHING)
def test_stages_that_log_nothing_do_not_reach_mlflow(stage: str) -> None:
    """Their outputs do not depend on MLflow (the dashboard logs the figure stages' pictures afterwards),
    so neither its code (tracking.py) nor an edit of it reruns them."""
    closure = code_closure(dvc_yaml.entries(MAIN_SPEC.read_text())[stage])
    assert ROOT / "src" / "potential_field" / "tracking.py" not in closure
    reached = {name for path in closure for name in dvc_yaml.imported_modules(path, "") if name.split(".")[0] == "mlflow"}
    assert not reached, f"stage {stage} imports {sorted(reached)}"


def test_the_schema_only_checks_what_the_stages_read() -> None:
    """Why the schema is no stage's dep (``VALIDATION_ONLY``): only config.py (which returns params.yaml
    as the file holds it), the docs generator and the registered model's check of its config artifact
    (`mlflow_model.config_schema`, no stage's code) import it, so no stage computes with its code."""
    from potential_field.config import load_params, read_params

    importers = sorted(
        str(path.relative_to(ROOT))
        for path in [*(ROOT / "src").rglob("*.py"), *(ROOT / "pipeline").rglob("*.py")]
        if any(name.split(".")[:2] == ["potential_field", "params_schema"] for name in dvc_yaml.imported_modules(path, ""))
    )
    assert importers == ["src/potential_field/config.py", "src/potential_field/params_docs.py", "src/potential_field/prediction/mlflow_model.py"]
    assert load_params(ROOT / "params.yaml") == read_params(ROOT / "params.yaml")
    assert not any(path.name == "params_schema.py" for path in code_closure("pipeline.train"))
