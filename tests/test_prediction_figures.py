"""Stage ``prediction_figures`` on the tiny trained fold: per example the picture of ``pf`` and the
before/after-fine-tuning picture of the same agent, byte-identical on a second run; the before/after
rows share their scales and carry their own errors in meters."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from potential_field.plotting import prediction_figures as module
from potential_field.plotting.prediction_figures import errors_m, finetuning_figure, prediction_figures, step_speeds_m
from potential_field.prediction.predictor import STAGEWISE, FoldNetworks

EXAMPLES = {kind: {"kind": kind, "fold": "eth", "source_file": "biwi_eth.txt", "benchmark": "eth_ucy", "dataset": "eth_ucy"} for kind in ("long", "turn", "social")}


def test_every_example_writes_its_three_pictures_byte_identical_on_a_second_run(trained_fold: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    models: list[str] = []
    real_load = FoldNetworks.load

    def spy(*args, **kwargs) -> FoldNetworks:
        models.append(kwargs.get("model", "default"))
        return real_load(*args, **kwargs)

    monkeypatch.setattr(module.FoldNetworks, "load", spy)
    first = prediction_figures(trained_fold, EXAMPLES, Path("a"), k=20, seed=0)
    second = prediction_figures(trained_fold, EXAMPLES, Path("b"), k=20, seed=0)
    assert first == [Path("a") / f"{kind}{suffix}.png" for kind in EXAMPLES for suffix in ("", "_finetuning", "_modes")]
    for a, b in zip(first, second, strict=True):
        data = a.read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 20_000, a
        assert data == b.read_bytes(), a
    assert models == ["default", STAGEWISE] * 2 * len(EXAMPLES)  # pf (FoldNetworks.load's default: fine-tuned full) and stage-wise


def test_errors_and_step_speeds_are_in_meters() -> None:
    truth = np.array([[1.0, 0.0], [2.0, 1.0], [3.0, 3.0]])
    ade_m, fde_m = errors_m(np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]), truth, 0.5)  # errors 0, 1, 3 cells
    assert ade_m == pytest.approx(2.0 / 3.0) and fde_m == pytest.approx(1.5)
    speeds = step_speeds_m(np.array([[-1.0, 0.0], [0.0, 0.0]]), np.array([[3.0, 4.0], [3.0, 4.0], [3.0, 5.0]]), 0.5)
    assert speeds == pytest.approx([2.5, 0.0, 0.5])  # steps of 5, 0 and 1 cells


def fields_of(scale: float, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Fields of one model over a 16 x 16 patch, 3 future steps; sigma_O up to ``scale`` rad."""
    angle = rng.uniform(-np.pi, np.pi, (16, 16))
    return {"direction": np.stack([np.cos(angle), np.sin(angle)]), "sigma_o": scale * rng.uniform(0, 1, (16, 16)),
            "speed_mean": np.full(3, scale), "speed_sd": np.full(3, 0.5), "mean": np.array([[9.0, 8.0], [10.0, 8.0], [11.0, 8.0]]),
            "samples": rng.uniform(6, 12, (4, 3, 2))}  # fmt: skip


def test_before_after_rows_share_their_scales_and_title_their_own_errors() -> None:
    rng = np.random.default_rng(0)
    before, after = fields_of(2.0, rng), fields_of(1.0, rng)
    batch = {"image": np.zeros((3, 16, 16)), "past_cells": np.array([[6.0, 8.0], [8.0, 8.0]]),
             "future_cells": np.array([[9.0, 8.0], [10.0, 9.0], [11.0, 11.0]])}  # fmt: skip
    fig = finetuning_figure([("before", before), ("after", after)], batch, "agent", 0.5)
    tops = [sub.axes[2].get_ylim() for sub in fig.subfigs]
    # largest of the truth's sqrt(5) x 0.5 = 1.12 m and the predictions' (S + sigma_S) x 0.5 m = 1.25 m (before), with 10 % room
    assert tops[0] == tops[1] == pytest.approx((0.0, 1.1 * 1.25))
    colour = [sub.axes[1].images[-1].get_clim() for sub in fig.subfigs]
    assert colour[0] == colour[1] == (0.0, pytest.approx(before["sigma_o"].max()))
    # the mean (9,8), (10,8), (11,8) misses the truth by 0, 1, 3 cells: ADE 4/3 x 0.5 m, FDE 3 x 0.5 m
    assert [sub._suptitle.get_text() for sub in fig.subfigs] == [
        f"{label}: single prediction ADE 0.67 m, FDE 1.50 m" for label in ("before", "after")
    ]  # fmt: skip
    plt.close(fig)


def test_the_modes_figure_draws_each_mode_numbered() -> None:
    steps = np.arange(1, 13, dtype=float)[:, None]
    modes = np.stack([np.hstack([16 + steps, np.full_like(steps, 16 + m)]) for m in range(3)])  # (3, 12, 2)
    fields = {"modes": modes, "direction": np.stack([np.ones((32, 32)), np.zeros((32, 32))])}
    batch = {"image": np.zeros((3, 32, 32)), "past_cells": np.column_stack([np.linspace(9, 16, 8), np.full(8, 16.0)]),
             "future_cells": modes[1]}  # fmt: skip
    fig = module.modes_figure(fields, batch, "three modes", (16.0, 16.0))
    ax = fig.axes[0]
    assert sorted(text.get_text() for text in ax.texts if text.get_text().isdigit()) == ["0", "1", "2"]
    ends = [tuple(line.get_xydata()[-1]) for line in ax.lines[:3]]
    assert ends == [tuple(mode[-1]) for mode in modes]
    assert "M = 3 learned modes" in ax.get_title()
    plt.close(fig)


def test_the_modes_figure_of_a_model_without_modes_draws_its_samples_so_named() -> None:
    steps = np.arange(1, 13, dtype=float)[:, None]
    samples = np.stack([np.hstack([16 + steps, np.full_like(steps, 14 + m)]) for m in range(4)])  # (4, 12, 2)
    fields = {"samples": samples, "direction": np.stack([np.ones((32, 32)), np.zeros((32, 32))])}
    batch = {"image": np.zeros((3, 32, 32)), "past_cells": np.column_stack([np.linspace(9, 16, 8), np.full(8, 16.0)]),
             "future_cells": samples[0]}  # fmt: skip
    fig = module.modes_figure(fields, batch, "no modes", (16.0, 16.0))
    ax = fig.axes[0]
    assert [tuple(line.get_xydata()[-1]) for line in ax.lines[:4]] == [tuple(path[-1]) for path in samples]
    assert "no learned modes (model.modes.count 0): K = 4 samples" in ax.get_title()
    plt.close(fig)
