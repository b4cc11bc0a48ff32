"""Memory follows the rows, windows and neighbour pairs, not the size of the numbers (issue 17, class 2):
a frame 20,000,000 steps away, many TrajNet segments, a crowd of neighbours within r."""

from __future__ import annotations

import tracemalloc
from collections.abc import Callable

import numpy as np
import pyarrow as pa
import pytest

from potential_field.data.schema import concat_sorted, trajectory_table
from potential_field.fields import targets
from potential_field.fields.targets import neighbour_pairs, neighbours_field
from potential_field.geometry.frames import PatchGeometry, agent_world_to_cell
from potential_field.windows.build import scene_windows, segment_windows

STEPS = 20
MB = 2**20


def rows(spans: dict[int, list[int]], frames_per_step: int = 10, dataset: str = "eth_ucy") -> pa.Table:
    """Agents present on the given grid steps; x = agent * 100 + step, y = -step."""
    frame = np.array([s * frames_per_step for a in spans for s in spans[a]], np.int64)
    agent = np.array([a for a in spans for _ in spans[a]], np.int64)
    xy = np.stack([agent * 100.0 + frame / frames_per_step, -frame / frames_per_step], axis=1)
    table = trajectory_table(dataset=dataset, scene="s", source_file="f.txt", frame=frame, t=frame * 0.04,
                             agent_id=agent, xy=xy, uv=xy * 10, agent_type="Pedestrian")  # fmt: skip
    return concat_sorted([table])


def peak_mb(call: Callable[[], object]) -> tuple[object, float]:
    """``call()`` and the peak of the memory it allocated (numpy and Arrow report to tracemalloc), MB."""
    tracemalloc.start()
    try:
        result = call()
        return result, tracemalloc.get_traced_memory()[1] / MB
    finally:
        tracemalloc.stop()


def test_one_row_20_million_frames_away_costs_no_memory() -> None:
    """The dense steps x agents grid needed 2,000,000 steps x 4 agents x 40 bytes (320 MB) here."""
    spans = {1: list(range(0, 30)), 2: list(range(0, 25)), 3: list(range(3, 40))}
    plain = scene_windows(rows(spans), 10, STEPS, 1, 2)
    far = rows({**spans, 4: [2_000_000]})  # frame 20,000,000
    gapped, peak = peak_mb(lambda: scene_windows(far, 10, STEPS, 1, 2))
    assert plain.num_rows > 0 and gapped.equals(plain)
    assert peak < 5, f"{peak:.1f} MB"


def test_an_agent_coming_back_after_a_huge_gap_has_its_windows_on_both_sides() -> None:
    late = list(range(10_000_000, 10_000_025))
    table, peak = peak_mb(lambda: scene_windows(rows({1: list(range(25)) + late, 2: list(range(25)) + late}), 10, STEPS, 1, 2))
    starts = sorted(set(table["start_frame"].to_pylist()))
    assert starts == [s * 10 for s in range(6)] + [s * 10 for s in range(10_000_000, 10_000_006)]
    assert table["is_target"].to_numpy(zero_copy_only=False).all() and peak < 5, f"{peak:.1f} MB"


def test_sparse_windows_equal_the_dense_definition_on_random_tracks() -> None:
    """Every member, target flag and presence mask of the dense (F, A) definition, on gappy random tracks."""
    rng = np.random.default_rng(3)
    spans = {}
    for a in range(1, 15):  # one to three runs of 3..40 consecutive steps each, on steps 0..79
        runs = [range(s, min(s + n, 80)) for s, n in zip(rng.integers(0, 70, 3), rng.integers(3, 40, 3), strict=True)]
        spans[a] = sorted({step for run in runs[: rng.integers(1, 4)] for step in run})
    table = scene_windows(rows(spans), 10, STEPS, 2, 2)
    present = np.zeros((80, 15), bool)
    for a, steps in spans.items():
        present[steps, a] = True
    windows = {}
    for w in range(0, 80 - STEPS + 1, 2):
        block = present[w : w + STEPS]
        if (block.all(axis=0)).sum() >= 2:
            windows[w * 10] = {a: (bool(block[:, a].all()), block[:, a].tolist()) for a in range(15) if block[:, a].any()}
    got: dict[int, dict] = {}
    for w, a, target, mask in zip(*(table[c].to_pylist() for c in ("window_id", "agent_id", "is_target", "present")), strict=True):
        got.setdefault(w, {})[a] = (target, mask)
    assert got == windows and len(windows) > 3


def test_segment_overlaps_equal_the_pairwise_definition_and_stay_small() -> None:
    rng = np.random.default_rng(1)
    starts = rng.choice(2_000, 300, replace=False)
    spans = {a + 1: list(range(s, s + STEPS)) for a, s in enumerate(starts)}
    table = segment_windows(rows(spans, 12, "sdd_trajnet"), 12, STEPS, "f.txt")
    first = {a: s[0] for a, s in spans.items()}
    want = sorted((t, m) for t in first for m in first if abs(first[t] - first[m]) < STEPS)
    got = list(zip(table["window_id"].to_pylist(), table["agent_id"].to_pylist(), strict=True))
    assert got == want  # the pairwise overlap, in (target, member) order
    # 20,000 segments one after another: the N x N overlap matrix needed 2 x 400 MB.
    many = rows({a: list(range(a * STEPS, (a + 1) * STEPS)) for a in range(1, 20_001)}, 12, "sdd_trajnet")
    lonely, peak = peak_mb(lambda: segment_windows(many, 12, STEPS, "f.txt"))
    assert lonely.num_rows == 20_000 and peak < 100, f"{peak:.1f} MB"


def _brute_pairs(xy: np.ndarray, present: np.ndarray, window: np.ndarray, is_target: np.ndarray, r: float) -> list[tuple]:
    return [(t, m) for t in np.flatnonzero(is_target) for m in range(len(xy))
            if t != m and window[t] == window[m] and present[t] and present[m] and np.linalg.norm(xy[m] - xy[t]) <= r]  # fmt: skip


@pytest.mark.parametrize("radius", [0.0, 0.7, 2.5, 100.0])
def test_neighbour_pairs_equal_the_all_pairs_definition(radius: float) -> None:
    rng = np.random.default_rng(int(radius * 10))
    n = 300
    xy = np.round(rng.uniform(-5, 5, (n, 2)), 1)  # a lattice: many pairs exactly r apart
    present, window, is_target = rng.random(n) < 0.9, rng.integers(0, 7, n) * 1000, rng.random(n) < 0.5
    got = list(zip(*neighbour_pairs(xy, present, window, is_target, radius), strict=True))
    assert got == _brute_pairs(xy, present, window, is_target, radius)


def test_a_crowd_within_r_is_rasterised_in_bounded_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    """1,500 agents within 1 m: 2.2 M pairs. Chunks of MAX_PAIRS keep memory flat and the field the same."""
    rng = np.random.default_rng(0)
    n, obs = 1500, 8
    xy = rng.uniform(0, 1, (n, 1, 2)) + 0.05 * np.arange(obs)[None, :, None]
    present, window, is_target = np.ones((n, obs), bool), np.zeros(n, int), np.zeros(n, bool)
    is_target[:40] = True
    geometry = PatchGeometry(height_cells=16, width_cells=16, metres_per_cell=0.75, agent_col_row=(6.0, 8.0))
    world_to_cell = agent_world_to_cell(xy[is_target], geometry)
    observed = targets.observe_targets(xy, present, window, is_target, world_to_cell, 5.0)
    whole, peak_whole = peak_mb(lambda: neighbours_field(observed, geometry, 1.5))
    monkeypatch.setattr(targets, "MAX_PAIRS", 5_000)
    chunked, peak_chunked = peak_mb(lambda: neighbours_field(observed, geometry, 1.5))
    for a, b in zip(whole, chunked, strict=True):
        np.testing.assert_array_equal(a, b)
    assert (whole[2] == n - 1).all()
    assert peak_chunked < peak_whole / 4, (peak_whole, peak_chunked)  # memory follows the chunk, not the crowd


def test_collisions_equal_the_all_pairs_definition_and_a_big_window_stays_small() -> None:
    from potential_field.evaluation.collisions import WindowMembers, collided

    rng = np.random.default_rng(5)
    m, steps = 200, 3
    member_window, member_xy = rng.integers(0, 4, m), np.round(rng.uniform(0, 3, (m, steps, 2)), 1)
    present = rng.random((m, steps)) < 0.8
    target_member = np.flatnonzero(rng.random(m) < 0.5)
    predicted = np.round(rng.uniform(0, 3, (len(target_member), 2, steps, 2)), 1)
    want = np.array([[any(j != own and member_window[j] == member_window[own] and present[j, t]
                          and np.linalg.norm(predicted[i, k, t] - member_xy[j, t]) < 0.3 for j in range(m) for t in range(steps))
                      for k in range(2)] for i, own in enumerate(target_member)])  # fmt: skip
    got = collided(predicted, WindowMembers(target_member, member_window), member_xy, present, 0.3)
    assert got.any() and np.array_equal(got, want)
    # One window of 5,000 agents, all targets: 25 M listed pairs and their (P, T, 2) gathers needed ~10 GB.
    n = 5000
    xy = rng.uniform(0, 100, (n, 12, 2))
    hit, peak = peak_mb(lambda: collided(xy + 0.05, WindowMembers(np.arange(n), np.zeros(n, int)), xy, np.ones((n, 12), bool), 0.2))
    assert hit.shape == (n,) and peak < 50, f"{peak:.1f} MB"
