"""benchmarks/budget_frontier.py against hand-worked histories: Lightning's early stopping, and the kept
checkpoint of a run whose epochs are ranked on a validation subset and chosen again on all samples."""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType

from conftest import REPO


def frontier() -> ModuleType:
    spec = importlib.util.spec_from_file_location("budget_frontier", REPO / "benchmarks" / "budget_frontier.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks its module up there
    spec.loader.exec_module(module)
    return module


SUBSET = (0.50, 0.40, 0.45, 0.38, 0.39, 0.41)  # epochs 0..5 on the subset


def test_early_stopping_keeps_the_first_lowest_and_stops_after_patience() -> None:
    budget = frontier()
    assert budget.early_stopped(SUBSET, patience=2, max_epochs=6) == (3, 0.38, 6)  # 0.39, 0.41 do not beat 0.38
    assert budget.early_stopped(SUBSET, patience=1, max_epochs=6) == (1, 0.40, 3)  # 0.45 after 0.40 stops at once
    assert budget.early_stopped(SUBSET, patience=3, max_epochs=3) == (1, 0.40, 3)


def test_the_kept_number_is_the_final_choice_and_unknown_where_a_candidate_was_never_rescored() -> None:
    budget = frontier()
    # The committed run (patience 2, 6 epochs) rescored its two best subset epochs, 3 and 4, on all samples.
    run = budget.Run("speed", "eth", 0, SUBSET, 60.0, {3: 0.42, 4: 0.41})
    assert budget.kept_value(run, patience=2, max_epochs=6, candidates=2) == (0.41, 6)  # epoch 4 wins on all samples
    assert budget.kept_value(run, patience=3, max_epochs=5, candidates=2) == (0.41, 5)  # same candidates: exact
    # Four epochs: the candidates are 3 and 1; epoch 1 was never scored on all samples.
    assert budget.kept_value(run, patience=2, max_epochs=4, candidates=2) == (None, 4)
    # Without a final choice the kept number is the subset's best.
    plain = budget.Run("speed", "eth", 0, SUBSET, 60.0, {})
    assert budget.kept_value(plain, patience=2, max_epochs=4, candidates=2) == (0.38, 4)
