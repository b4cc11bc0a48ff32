"""Bilinear reads on the cell grid: hand-computed values at centres, midpoints and outside."""

import pytest
import torch

from potential_field.models.sampling import cells_to_grid, read_at


@pytest.fixture
def maps() -> torch.Tensor:
    """(2, 2, 2, 3): sample n, channel c, cell (r, col) = 100·n + 10·c + 3·r + col."""
    n, c, r, col = torch.meshgrid(
        torch.arange(2.0), torch.arange(2.0), torch.arange(2.0), torch.arange(3.0), indexing="ij"
    )
    return 100 * n + 10 * c + 3 * r + col


def test_grid_edges_and_centres() -> None:
    corners = torch.tensor([[0.0, 0.0], [3.0, 2.0], [0.5, 0.5]])
    expected = torch.tensor([[-1.0, -1.0], [1.0, 1.0], [-1.0 + 1 / 3, -0.5]])
    torch.testing.assert_close(cells_to_grid(corners, height=2, width=3), expected)


def test_cell_centres_return_the_cell(maps: torch.Tensor) -> None:
    rows, cols = torch.meshgrid(torch.arange(2), torch.arange(3), indexing="ij")
    centres = torch.stack([cols.flatten() + 0.5, rows.flatten() + 0.5], dim=-1).double()
    values = read_at(maps, centres.expand(2, -1, -1))
    assert values.shape == (2, 6, 2)
    for n in range(2):
        for c in range(2):
            torch.testing.assert_close(values[n, :, c], maps[n, c].flatten())


def test_midpoints_return_means(maps: torch.Tensor) -> None:
    positions = torch.tensor([[[1.0, 0.5], [0.5, 1.0], [2.0, 1.0]]]).expand(2, -1, -1)
    values = read_at(maps, positions)
    for n in range(2):
        for c in range(2):
            m = maps[n, c]
            torch.testing.assert_close(values[n, 0, c], (m[0, 0] + m[0, 1]) / 2)  # between columns
            torch.testing.assert_close(values[n, 1, c], (m[0, 0] + m[1, 0]) / 2)  # between rows
            torch.testing.assert_close(values[n, 2, c], m[:, 1:].mean())  # four centres


def test_outside_returns_the_border(maps: torch.Tensor) -> None:
    positions = torch.tensor(
        [[[-5.0, 0.5], [10.0, 1.5], [0.2, 0.5], [1.5, -3.0], [-1.0, 9.0]]]
    ).expand(2, -1, -1)
    values = read_at(maps, positions)
    for n in range(2):
        for c in range(2):
            m = maps[n, c]
            expected = torch.stack([m[0, 0], m[1, 2], m[0, 0], m[0, 1], m[1, 0]])
            torch.testing.assert_close(values[n, :, c], expected)


def test_read_is_differentiable_in_maps(maps: torch.Tensor) -> None:
    maps = maps.clone().requires_grad_(True)
    read_at(maps, torch.tensor([[[1.0, 0.5]], [[1.5, 1.5]]])).sum().backward()
    expected = torch.zeros_like(maps)
    expected[0, :, 0, 0] = expected[0, :, 0, 1] = 0.5
    expected[1, :, 1, 1] = 1.0
    torch.testing.assert_close(maps.grad, expected)


@pytest.mark.parametrize("shape", [(2, 3), (3, 3, 2), (2, 3, 3)])
def test_bad_positions_raise(maps: torch.Tensor, shape: tuple[int, ...]) -> None:
    with pytest.raises(ValueError, match="positions_cr"):
        read_at(maps, torch.zeros(shape))
