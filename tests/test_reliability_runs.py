"""Reliability, slow part: every stage of the tiny DVC project (one ETH/UCY fold, `dvc repro report`),
rerun in a fresh process with the same inputs, writes the same bytes."""

from __future__ import annotations

from pathlib import Path

import pytest

from tiny_dvc import STAGES, assert_same_outputs, copy_project, lock_outs, ran_stages, reference, run  # noqa: F401 (fixture)

pytestmark = pytest.mark.slow


# --- determinism ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def rerun_project(reference: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return copy_project(reference, tmp_path_factory.mktemp("rerun") / "project")


@pytest.mark.parametrize("stage", STAGES)
def test_stage_rerun_is_byte_identical(rerun_project: Path, reference: Path, stage: str) -> None:
    """Same inputs, config and seed, a fresh process: the same bytes (Parquet, .npy tensors,
    checkpoints, reports) and the same training and evaluation metrics, timing fields aside."""
    done = run(rerun_project, "dvc", "repro", "--force", "--single-item", stage)
    assert ran_stages(done.stdout) == {stage}
    assert lock_outs(rerun_project)[stage] == lock_outs(reference)[stage]
    assert_same_outputs(rerun_project, reference, stage)
