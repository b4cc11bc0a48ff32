"""What an edit reruns, on the tiny DVC project after `dvc repro report` (tests/tiny_dvc.py): a key's
description (src/potential_field/params_descriptions.yaml) is no stage's dependency, so editing it
changes no stage; an edit of the schema's code changes every stage that validates params.yaml."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tiny_dvc import STAGES, copy_project, reference, run  # noqa: F401 (fixture)

pytestmark = pytest.mark.slow


def changed_stages(project: Path) -> set[str]:
    """The stages `dvc status` reports changed (of those `dvc repro report` ran: the others never ran)."""
    return set(json.loads(run(project, "dvc", "status", "--json").stdout)) & set(STAGES)


def test_a_description_edit_changes_no_stage_and_a_schema_edit_every_one(reference: Path, tmp_path: Path) -> None:
    project = copy_project(reference, tmp_path / "project")
    assert changed_stages(project) == set()
    descriptions = project / "src" / "potential_field" / "params_descriptions.yaml"
    edited = descriptions.read_text().replace("Seconds between two trajectory steps.", "Seconds between two trajectroy steps.")
    assert edited != descriptions.read_text()
    descriptions.write_text(edited)
    assert changed_stages(project) == set()
    schema = project / "src" / "potential_field" / "params_schema.py"
    schema.write_text(schema.read_text() + "\n# an edit of the schema's code\n")
    assert changed_stages(project) == set(STAGES)
