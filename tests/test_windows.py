"""Windows: the ETH/UCY sliding-window protocol and the TrajNet segment protocol, on hand-built tracks."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from potential_field.data.schema import trajectory_table, concat_sorted
from potential_field.errors import InputError
from potential_field.windows.build import build_windows, scene_windows, segment_windows
from potential_field.windows.schema import fixed_list_to_numpy

STEPS = 20


def tracks(spans: dict[int, tuple[int, int]], frames_per_step: int = 10, dataset: str = "eth_ucy") -> pa.Table:
    """Agents present on grid steps [first, last] (inclusive); position x = agent*100 + step, y = -step."""
    frame, agent, xy = [], [], []
    for a, (first, last) in spans.items():
        for step in range(first, last + 1):
            frame.append(step * frames_per_step)
            agent.append(a)
            xy.append((a * 100 + step, -step))
    xy = np.array(xy, dtype=float)
    table = trajectory_table(
        dataset=dataset, scene="s", source_file="f.txt", frame=np.array(frame), t=np.array(frame) * 0.04,
        agent_id=np.array(agent), xy=xy, uv=xy * 10, agent_type="Pedestrian",
    )  # fmt: skip
    return concat_sorted([table])


def test_scene_windows_targets_and_neighbours() -> None:
    # A: steps 0..21, B: 0..19, C: 2..30, D: 25..26 (never in a counted window with 2 full agents).
    table = scene_windows(tracks({1: (0, 21), 2: (0, 19), 3: (2, 30), 4: (25, 26)}), 10, STEPS, 1, 2)
    rows = table.to_pandas()
    # Window starts 0..11 exist on the grid (31 steps); >= 2 agents fully present only for start 0 (A, B)
    # and 2 (A, C): start 1 has A full, B missing step 20, C missing step 1.
    assert sorted(rows.window_id.unique()) == [0, 20]
    w0 = rows[rows.window_id == 0]
    assert dict(zip(w0.agent_id, w0.is_target)) == {1: True, 2: True, 3: False}  # C is a partial neighbour
    present_c = np.array(w0[w0.agent_id == 3].present.iloc[0])
    assert not present_c[:2].any() and present_c[2:].all()
    w2 = rows[rows.window_id == 20]
    assert dict(zip(w2.agent_id, w2.is_target)) == {1: True, 2: False, 3: True}
    xy = fixed_list_to_numpy(table["xy"], (STEPS, 2))
    a_in_w2 = xy[(rows.window_id == 20).to_numpy() & (rows.agent_id == 1).to_numpy()][0]
    np.testing.assert_array_equal(a_in_w2[:, 0], 100 + np.arange(2, 22))
    np.testing.assert_array_equal(xy[~np.stack(rows.present.to_numpy())], 0.0)  # absent steps are zeroed


def test_stride_and_min_agents() -> None:
    spans = {1: (0, 40), 2: (0, 40), 3: (0, 40)}
    assert len(scene_windows(tracks(spans), 10, STEPS, 1, 2).to_pandas().window_id.unique()) == 22
    assert len(scene_windows(tracks(spans), 10, STEPS, 5, 2).to_pandas().window_id.unique()) == 5
    assert scene_windows(tracks({1: (0, 40), 2: (0, 10)}), 10, STEPS, 1, 2).num_rows == 0


def test_target_types_keep_other_agents_as_neighbours() -> None:
    table = tracks({1: (0, 19), 2: (0, 19)})
    types = np.where(table["agent_id"].to_numpy() == 2, "Biker", "Pedestrian")
    table = table.set_column(table.schema.get_field_index("agent_type"), "agent_type", pa.array(types))
    rows = scene_windows(table, 10, STEPS, 1, 1, ["Pedestrian"]).to_pandas()
    assert dict(zip(rows.agent_id, rows.is_target)) == {1: True, 2: False}  # the biker is a full neighbour
    assert scene_windows(table, 10, STEPS, 1, 1, ["Skater"]).num_rows == 0  # no eligible target: no window
    assert scene_windows(table, 10, STEPS, 1, 1).to_pandas().is_target.all()  # no filter: every type


def test_window_on_frame_grid_not_on_present_frames() -> None:
    # Nobody is present on steps 10..14: a window over the gap would jump 2 s; it must not count.
    spans = {1: (0, 9), 2: (0, 9)}
    gap = tracks(spans)
    after = tracks({1: (15, 40), 2: (15, 40)})
    table = scene_windows(pa.concat_tables([gap, after]).sort_by([("frame", "ascending")]), 10, STEPS, 1, 2)
    assert table.to_pandas().window_id.min() == 150


def test_segment_windows_overlap_in_time() -> None:
    # TrajNet: three 20-step segments; 2 starts 5 steps after 1; 3 starts after 1 ends but overlaps 2.
    table = segment_windows(tracks({1: (0, 19), 2: (5, 24), 3: (22, 41)}, 12, "sdd_trajnet"), 12, STEPS, "f.txt")
    rows = table.to_pandas()
    members = {w: sorted(rows[rows.window_id == w].agent_id) for w in (1, 2, 3)}
    assert members == {1: [1, 2], 2: [1, 2, 3], 3: [2, 3]}
    assert rows.is_target.sum() == 3 and (rows[rows.is_target].agent_id == rows[rows.is_target].window_id).all()
    in_1 = rows[(rows.window_id == 1) & (rows.agent_id == 2)]
    present = np.array(in_1.present.iloc[0])
    np.testing.assert_array_equal(present, np.arange(STEPS) >= 5)
    xy = fixed_list_to_numpy(table["xy"], (STEPS, 2))[in_1.index[0]]
    np.testing.assert_array_equal(xy[5:, 0], 200 + np.arange(5, 20))  # member's own steps 5..19 aligned


def test_segment_of_wrong_length_is_an_error() -> None:
    with pytest.raises(InputError, match="agent 1 has 19 steps"):
        segment_windows(tracks({1: (0, 18)}, 12, "sdd_trajnet"), 12, STEPS, "f.txt")


def test_build_windows_dispatch_and_sorting() -> None:
    cfg = {"protocol": "scene", "obs_len": 8, "pred_len": 12, "stride": 1, "min_agents": 2}
    table = build_windows(tracks({2: (0, 25), 1: (0, 25)}), cfg, 10, "raw")
    keys = list(zip(table["window_id"].to_pylist(), table["agent_id"].to_pylist()))
    assert keys == sorted(keys) and len(keys) == 2 * 7
