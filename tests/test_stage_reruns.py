"""What an edit reruns, on the tiny DVC project after `dvc repro report` (tests/tiny_dvc.py). A key's
description (src/potential_field/params_descriptions.yaml) is no stage's dependency, and neither is the
schema's code (it only checks params.yaml: pipeline/dvc_yaml.py, VALIDATION_ONLY): a new model key
changes the stages that read `model` only. Code every stage runs (config.py) changes every stage."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from tiny_dvc import STAGES, copy_project, reference, run  # noqa: F401 (fixture)

pytestmark = pytest.mark.slow


def changed_stages(project: Path) -> set[str]:
    """The stages `dvc status` reports changed (of those `dvc repro report` ran: the others never ran)."""
    return set(json.loads(run(project, "dvc", "status", "--json").stdout)) & set(STAGES)


def replace_once(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert text.count(old) == 1, (path, old)
    path.write_text(text.replace(old, new))


def test_descriptions_and_schema_keys_rerun_only_what_reads_them(reference: Path, tmp_path: Path) -> None:
    project = copy_project(reference, tmp_path / "project")
    code = project / "src" / "potential_field"
    assert changed_stages(project) == set()
    replace_once(code / "params_descriptions.yaml", "Seconds between two trajectory steps.", "Seconds between two trajectroy steps.")
    assert changed_stages(project) == set()

    replace_once(code / "params_schema.py", "    relative_to_last_speed: bool\n", "    relative_to_last_speed: bool\n    extra_key: int\n")
    params = yaml.safe_load((project / "params.yaml").read_text())
    params["model"]["speed"]["extra_key"] = 1
    (project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    check = "import sys; sys.path.insert(0, 'src'); from potential_field.config import load_params; load_params()"
    run(project, "python", "-c", check)  # the project's schema accepts the new key
    assert changed_stages(project) == {"train@eth", "finetune@eth", "evaluate@eth"}  # the stages with params model(.speed)

    (code / "config.py").write_text((code / "config.py").read_text() + "\n# code every stage runs\n")
    assert changed_stages(project) == set(STAGES)
