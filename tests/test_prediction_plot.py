"""``predict --plot``'s picture (``plotting.predictions``): a legend, a caption, and a shading that says what it counts."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from potential_field.plotting.predictions import DENSITY_BIN_PX, density_rgba, predictions_figure, shading_caption


def test_the_density_is_opaque_where_the_samples_are_and_clear_elsewhere() -> None:
    # 30 positions in the pixel bin (x 40..47, y 16..23) of a 128 x 64 image, one far away at (120, 60)
    points = np.vstack([np.tile([[43.0, 20.0]], (30, 1)), [[120.0, 60.0]]])
    rgba = density_rgba(points, 128, 64)
    assert rgba.shape == (64 // DENSITY_BIN_PX, 128 // DENSITY_BIN_PX, 4)  # (rows, cols) = (y bins, x bins)
    alpha = rgba[..., 3]
    assert np.unravel_index(alpha.argmax(), alpha.shape) == (2, 5) and alpha.max() == pytest.approx(0.7)
    assert alpha[7, 0] < 0.01  # no sample near the bottom-left corner: the smoothing's tail only, invisible
    assert 0 < alpha[7, 15] < 0.25 * alpha.max()  # one sample of 31: faint


def test_the_picture_names_each_line_and_says_what_it_shows() -> None:
    image = np.zeros((64, 128, 3), np.uint8)
    history = [np.array([[10.0, 30.0], [20.0, 30.0]])]
    mean = np.array([[[30.0, 30.0], [40.0, 30.0]]])
    samples = mean[:, None] + np.array([0.0, 3.0, -3.0])[None, :, None, None]  # (1, 3, 2, 2)
    fig = predictions_figure(image, history, mean, samples, "slice", "fold zara1, sampler modes, K = 3")
    labels = [text.get_text() for text in fig.axes[0].get_legend().get_texts()]
    assert labels == ["observed history", "current position", "mean prediction", "K = 3 samples (one colour each)", "density of the samples (caption)"]
    assert fig.get_supxlabel() == f"fold zara1, sampler modes, K = 3\n{shading_caption()}"
    assert f"{DENSITY_BIN_PX}-px bins" in shading_caption()
    plt.close(fig)
