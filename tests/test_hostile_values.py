"""Values far outside any scene, and identifiers that are not exact integers (issue 17, classes 1 and 8).

The numeric core (the rasteriser, the neighbours' field) must return quickly with a sane field for
any finite input, so each such call runs in a subprocess with a timeout: a segfault or an endless
loop fails the test instead of the test run. Every reader (ETH/UCY, TrajNet, SDD raw, predict's
tracks) rejects coordinates beyond ``data.<dataset>.limits.world_bound_m``, steps faster than
``max_speed_mps``, and identifiers that are not exact int64 integers, with one line naming the line.
"""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pipeline import ingest as ingest_stage
from potential_field.cli import main as cli_main
from potential_field.config import run_stage
from potential_field.data.limits import check_speeds, check_world_bound
from potential_field.data.text_table import exact_integers
from potential_field.errors import InputError
from potential_field.prediction.user_tracks import read_tracks
from test_reliability import fails_with, no_files_under, user_tracks  # noqa: F401 (a fixture)

HUGE = [1e19, 1e30, 1e300, -1e300, np.finfo(np.float64).max]


def _run_isolated(code: str, timeout: float = 120.0) -> str:
    """Run ``code`` in a fresh interpreter; a crash (segfault) or a hang fails with what it printed."""
    try:
        done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"did not finish within {timeout} s")
    assert done.returncode == 0, f"exit code {done.returncode}\n{done.stdout}\n{done.stderr}"
    return done.stdout


# --- the rasteriser: safe for any finite input ---------------------------------------------------

RASTER_CASE = """
import time
import numpy as np
from potential_field.fields.raster import rasterize_potentials, rasterize_potentials_summed

v = {value!r}
grid_hw, width = (32, 32), 1.5
# A point far off along x, along y and along both, between ordinary points; and a lone far point.
points = np.array([
    [[10.0, 10.0], [v, 12.0], [14.0, 20.0]],
    [[10.0, 10.0], [12.0, v], [14.0, 20.0]],
    [[5.0, 5.0], [v, v], [-v, v]],
    [[v, -v], [np.nan, np.nan], [v, v]],
])
valid = np.ones((4, 3), bool)
valid[3, 1] = False
pots = np.tile([1.0, 0.0, -1.0], (4, 1))
start = time.perf_counter()
field, visited = rasterize_potentials(points, pots, valid, grid_hw, width)
summed, union = rasterize_potentials_summed(points, pots, valid, np.array([0, 0, 1, 1]), 2, grid_hw, width)
elapsed = time.perf_counter() - start
assert field.shape == (4, 32, 32) and np.isfinite(field).all() and np.abs(field).max() <= 1.0
assert np.isfinite(summed).all() and (union == visited[[0, 2]] | visited[[1, 3]]).all()
assert visited[:2].sum(axis=(1, 2)).min() > 10 and not visited[3].any()  # the near segments are drawn, the far point is not
print(elapsed)
"""


@pytest.mark.parametrize("value", HUGE, ids=str)
def test_raster_is_safe_for_huge_coordinates(value: float) -> None:
    elapsed = float(_run_isolated(RASTER_CASE.format(value=value)).strip())
    assert elapsed < 5.0  # the kernel itself (compiled code cached or not): a clamped cell range per segment


def _brute_force_segment(a: np.ndarray, b: np.ndarray, pa_: float, pb_: float, grid_hw: tuple[int, int], width: float):
    """Float64 reference of one segment: distance of each cell centre to it, the nearest point's potential."""
    rows, cols = np.mgrid[0 : grid_hw[0], 0 : grid_hw[1]]
    centres = np.stack([cols + 0.5, rows + 0.5], -1)
    ab = b - a
    t = np.clip(((centres - a) @ ab) / (ab @ ab), 0.0, 1.0)
    dist = np.linalg.norm(centres - a - t[..., None] * ab, axis=-1)
    return np.where(dist <= width / 2, pa_ + t * (pb_ - pa_), 0.0), dist <= width / 2


@pytest.mark.parametrize("scale", [1e5, 1e19, 1e30, 1e300])
@pytest.mark.parametrize("direction", [(1.0, 0.5), (-1.0, 0.25), (0.3, -1.0)], ids=["right", "left", "up"])
def test_raster_clips_a_far_segment_exactly(scale: float, direction: tuple[float, float]) -> None:
    """A segment towards a far point draws the cells of its ray through the grid, as float64 geometry says."""
    from potential_field.fields.raster import rasterize_potentials

    a, d, grid_hw, width = np.array([15.3, 16.1]), np.array(direction), (32, 32), 2.0
    field, visited = rasterize_potentials(np.array([[a, a + scale * d]]), np.array([[1.0, -1.0]]), np.ones((1, 2), bool), grid_hw, width)
    reach = 60.0  # past the grid: same cells, potential falls 2 over the whole segment, i.e. ~0 inside the grid
    ref_field, ref_visited = _brute_force_segment(a, a + reach * d, 1.0, 1.0 - 2.0 * reach / scale, grid_hw, width)
    np.testing.assert_array_equal(visited[0], ref_visited)
    np.testing.assert_allclose(field[0], ref_field, atol=1e-5)


NEIGHBOUR_CASE = """
import numpy as np
from potential_field.fields.targets import neighbours_field, observe_targets
from potential_field.geometry.frames import PatchGeometry, agent_world_to_cell

v = {value!r}
t = np.arange(8)[:, None] * np.array([0.4, 0.1])
target = t + np.array([0.0, 0.0])
neighbour = t + np.array([1.0, 1.0])
neighbour[2] = [v, 3.0]  # one far point in the neighbour's observed past (what `predict` got)
xy = np.stack([target, neighbour])
present = np.ones((2, 8), bool)
is_target = np.array([True, False])
geometry = PatchGeometry.centred(32, 32, 0.75)
observed = observe_targets(xy, present, np.zeros(2, int), is_target, agent_world_to_cell(xy[:1], geometry), 5.0)
field, visited, count = neighbours_field(observed, geometry, 1.5)
assert count.tolist() == [1] and np.isfinite(field).all() and visited.any()
"""


@pytest.mark.parametrize("value", [1e19, 1e30, -1e30], ids=str)
def test_neighbours_field_with_a_far_neighbour_point_finishes(value: float) -> None:
    """The `predict` crash: one neighbour coordinate of 1e19 m segfaulted, 1e30 spun forever."""
    _run_isolated(NEIGHBOUR_CASE.format(value=value))


# --- the limits themselves ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "ok"),
    [(10000.0, True), (-10000.0, True), (10000.01, False), (-1e19, False), (1e300, False), (3.5e38, False), (np.nan, False)],
    ids=str,
)
def test_world_bound_is_inclusive(value: float, ok: bool) -> None:
    xy = np.array([[0.0, 0.0], [1.0, value]])
    check = lambda: check_world_bound(Path("f.txt"), np.array([3, 4]), xy, ("x", "y"), 10000.0, "k")  # noqa: E731
    if ok:
        check()
    else:
        with pytest.raises(InputError, match=r"^f.txt:4: y .* is outside the world bound of ±10000 m \(k\)$"):
            check()


def test_speed_names_the_later_row_of_the_first_fast_step_in_file_order() -> None:
    frame = np.array([0, 10, 0, 10, 20])
    agent = np.array([1, 1, 2, 2, 1])
    xy = np.array([[0.0, 0.0], [6.0, 0.0], [0.0, 0.0], [6.1, 0.0], [6.0, 7.0]])  # agent 1: 6 m and 7 m in 0.4 s
    with pytest.raises(InputError, match=r"^f.txt:2: agent 1 moves 6.0 m in 0.4 s since line 1 \(15.0 m/s\), faster than k.max_speed_mps = 14.9$"):
        check_speeds(Path("f.txt"), np.arange(1, 6), frame, agent, xy, 0.04, 14.9, "k")
    check_speeds(Path("f.txt"), np.arange(1, 6), frame, agent, xy, 0.04, 17.6, "k")  # 17.5 m/s is the fastest


# --- identifiers: exact integers within int64 -----------------------------------------------------

GOOD_IDS = [("7", 7), ("+7", 7), ("-3", -3), ("780.0", 780), ("780.", 780), ("007", 7),
            ("9223372036854775807", 2**63 - 1), ("-9223372036854775808", -(2**63)), ("9007199254740993", 2**53 + 1)]  # fmt: skip
BAD_IDS = [("1.5", "is not an integer"), ("1e30", "is not an integer"), ("7a", "is not an integer"), ("nan", "is not an integer"),
           ("", "is not an integer"), ("0x10", "is not an integer"), ("9223372036854775808", "is outside the int64 range"),
           ("-9223372036854775809", "is outside the int64 range")]  # fmt: skip


@pytest.mark.parametrize(("text", "value"), GOOD_IDS, ids=[g[0] for g in GOOD_IDS])
def test_identifier_text_is_parsed_exactly(text: str, value: int) -> None:
    assert exact_integers(np.array(["1", text]), "frame", Path("f"), np.array([1, 2])).tolist() == [1, value]


@pytest.mark.parametrize(("text", "message"), BAD_IDS, ids=[b[0] or "empty" for b in BAD_IDS])
def test_identifier_text_that_is_not_an_exact_int64(text: str, message: str) -> None:
    with pytest.raises(InputError, match=f"^f:9: agent id '{text}' {message}"):
        exact_integers(np.array(["1", text]), "agent id", Path("f"), np.array([8, 9]))


TYPED_IDS = [
    (np.array([1.0, 1.5]), "1.5 is not an integer"),
    (np.array([1.0, 1e30]), "1e+30 is outside the int64 range"),
    (np.array([1.0, np.nan]), "nan is not an integer"),
    (np.array([1.0, np.inf]), "inf is not an integer"),
    (np.array([1, 2**63], dtype=np.uint64), "9223372036854775808 is outside the int64 range"),
    (np.array([1, "7a"], dtype=object), "'7a' is not an integer"),
    (np.array([1, 2**70], dtype=object), "1180591620717411303424 is outside the int64 range"),
    (np.array([1, None], dtype=object), "None is not an integer"),
    (np.array([True, False]), "True is not an integer"),
    (np.array([1, 2], dtype="timedelta64[s]"), "holds timedelta64[s] values (dates or durations), need integers"),  # was a TypeError
    (np.array(["2020-01-01"], dtype="datetime64[D]"), "holds datetime64[D] values (dates or durations), need integers"),
]


@pytest.mark.parametrize(("values", "message"), TYPED_IDS, ids=[str(t[0].dtype) + "-" + t[1].split()[0] for t in TYPED_IDS])
def test_typed_identifier_columns(values: np.ndarray, message: str) -> None:
    with pytest.raises(InputError, match=r"^t.parquet: agent_id " + re.escape(message)):
        exact_integers(values, "agent_id", Path("t.parquet"), None)


def test_typed_identifier_columns_accept_exact_integers() -> None:
    assert exact_integers(np.array([1.0, 2.0**62]), "frame", Path("t"), None).tolist() == [1, 2**62]
    assert exact_integers(np.array([3, 2**63 - 1], dtype=np.uint64), "frame", Path("t"), None).tolist() == [3, 2**63 - 1]
    assert exact_integers(np.array([4, "5", 6.0], dtype=object), "frame", Path("t"), None).tolist() == [4, 5, 6]


# --- ingest: every reader checks bounds, speeds and identifiers -----------------------------------

ETH_TEST = Path("data/raw/eth_ucy/sgan_splits/eth/test/biwi_eth.txt")
TRAJNET = Path("data/raw/sdd/trajnet_split/train/gates_2.txt")
RAW_SDD = Path("data/raw/sdd/raw/gates/video2/annotations.txt")


def _set_field(path: Path, index: int, column: int, value: str) -> None:
    """Field ``column`` of line ``index`` (0-based) of a whitespace-separated file becomes ``value``."""
    lines = path.read_text().splitlines(keepends=True)
    fields = lines[index].split()
    fields[column] = value
    lines[index] = " ".join(fields) + "\n"
    path.write_text("".join(lines))


def _move(path: Path, index: int, dx: float) -> None:
    """Line ``index`` of a ``frame id x y`` file moves ``dx`` meters along x."""
    x = float(path.read_text().splitlines()[index].split()[2])
    _set_field(path, index, 2, f"{x + dx:.4f}")


def _shift_box(path: Path, index: int, dx: int) -> None:
    """Box of line ``index`` of an SDD annotation file moves ``dx`` pixels along x."""
    fields = path.read_text().splitlines()[index].split()
    _set_field(path, index, 1, str(int(fields[1]) + dx))
    _set_field(path, index, 3, str(int(fields[3]) + dx))


INGEST_CASES = [
    # (id, dataset, corruption, message, where)
    ("eth_x_1e19", "eth_ucy", lambda: _set_field(ETH_TEST, 4, 2, "1e19"), "x 1e+19 m is outside the world bound of ±10000 m (data.eth_ucy.limits.world_bound_m)", f"{ETH_TEST}:5:"),
    ("eth_y_1e300", "eth_ucy", lambda: _set_field(ETH_TEST, 2, 3, "-1e300"), "y -1e+300 m is outside the world bound", f"{ETH_TEST}:3:"),
    ("eth_beyond_float32", "eth_ucy", lambda: _set_field(ETH_TEST, 2, 2, "4e38"), "x 4e+38 m is outside the world bound", f"{ETH_TEST}:3:"),
    ("eth_just_beyond_bound", "eth_ucy", lambda: _set_field(ETH_TEST, 2, 2, "10000.5"), "x 10000.5 m is outside the world bound", f"{ETH_TEST}:3:"),
    ("eth_teleport", "eth_ucy", lambda: _move(ETH_TEST, 0, 50.0), "faster than data.eth_ucy.limits.max_speed_mps = 15", f"{ETH_TEST}:"),
    ("eth_frame_fraction", "eth_ucy", lambda: _set_field(ETH_TEST, 3, 0, "810.5"), "frame '810.5' is not an integer", f"{ETH_TEST}:4:"),
    ("eth_agent_1e30", "eth_ucy", lambda: _set_field(ETH_TEST, 3, 1, "1e30"), "agent id '1e30' is not an integer", f"{ETH_TEST}:4:"),
    ("eth_agent_beyond_int64", "eth_ucy", lambda: _set_field(ETH_TEST, 3, 1, "9223372036854775808"), "agent id '9223372036854775808' is outside the int64 range", f"{ETH_TEST}:4:"),
    ("eth_agent_text", "eth_ucy", lambda: _set_field(ETH_TEST, 3, 1, "7a"), "agent id '7a' is not an integer", f"{ETH_TEST}:4:"),
    ("eth_frame_nan", "eth_ucy", lambda: _set_field(ETH_TEST, 3, 0, "nan"), "frame 'nan' is not an integer", f"{ETH_TEST}:4:"),
    ("trajnet_x_1e30", "sdd_trajnet", lambda: _set_field(TRAJNET, 5, 2, "1e30"), "x 1e+30 m is outside the world bound of ±10000 m (data.sdd_trajnet.limits.world_bound_m)", f"{TRAJNET}:6:"),
    ("trajnet_teleport", "sdd_trajnet", lambda: _move(TRAJNET, 5, 200.0), "faster than data.sdd_trajnet.limits.max_speed_mps = 100", f"{TRAJNET}:"),
    ("trajnet_agent_fraction", "sdd_trajnet", lambda: _set_field(TRAJNET, 5, 1, "101.5"), "agent id '101.5' is not an integer", f"{TRAJNET}:6:"),
    ("trajnet_tiny_ratio", "sdd_trajnet", lambda: Path("data/raw/sdd/H_SDD.txt").write_text(Path("data/raw/sdd/H_SDD.txt").read_text().replace("0.037272793", "1e-40")), "does not fit float32", f"{TRAJNET}:1:"),
    ("raw_box_1e19", "sdd_raw", lambda: _set_field(RAW_SDD, 6, 3, "1e19"), "xmax 1e+19 px (3.7272793e+17 m) is outside the world bound of ±10000 m (data.sdd_raw.limits.world_bound_m)", f"{RAW_SDD}:7:"),
    ("raw_box_spans_everything", "sdd_raw", lambda: (_set_field(RAW_SDD, 6, 1, "-1e308"), _set_field(RAW_SDD, 6, 3, "1e308")), "xmin -1e+308 px", f"{RAW_SDD}:7:"),
    ("raw_teleport", "sdd_raw", lambda: _shift_box(RAW_SDD, 12, 30000), "faster than data.sdd_raw.limits.max_speed_mps = 50", f"{RAW_SDD}:13:"),
    ("raw_track_beyond_int64", "sdd_raw", lambda: _set_field(RAW_SDD, 6, 0, "9223372036854775808"), "track_id '9223372036854775808' is outside the int64 range", f"{RAW_SDD}:7:"),
    ("raw_frame_fraction", "sdd_raw", lambda: _set_field(RAW_SDD, 6, 5, "6.5"), "frame '6.5' is not an integer", f"{RAW_SDD}:7:"),
]


@pytest.mark.parametrize(("dataset", "corrupt", "message", "where"), [c[1:] for c in INGEST_CASES], ids=[c[0] for c in INGEST_CASES])
def test_ingest_rejects_hostile_values(tiny_project: Path, capsys, dataset, corrupt, message, where) -> None:
    corrupt()
    fails_with(capsys, lambda: run_stage(ingest_stage.main, ["--dataset", dataset]), message, where)
    no_files_under("data/trajectories")


def test_ids_beyond_2_53_stay_distinct(tiny_project: Path) -> None:
    """Two agents 2**53 and 2**53 + 1 (one float64 value) are two agents, their ids exact."""
    lines = ETH_TEST.read_text().splitlines(keepends=True)
    ids = {"1.0": str(2**53), "2.0": str(2**53 + 1)}
    ETH_TEST.write_text("".join(_with_id(line, ids) for line in lines))
    run_stage(ingest_stage.main, ["--dataset", "eth_ucy"])
    table = pq.read_table("data/trajectories/eth_ucy.parquet").to_pandas()
    agents = set(table[table.source_file == "biwi_eth.txt"].agent_id)
    assert {2**53, 2**53 + 1} <= agents and 1 not in agents and 2 not in agents


def _with_id(line: str, ids: dict[str, str]) -> str:
    fields = line.split("\t")
    fields[1] = ids.get(fields[1], fields[1])
    return "\t".join(fields)


# --- predict's tracks -----------------------------------------------------------------------------

DATA_CFG = {"frames_per_step": 10, "seconds_per_step": 0.4, "limits": {"world_bound_m": 10000.0, "max_speed_mps": 15.0}}


def _tracks(n_agents: int = 3, steps: int = 8) -> pd.DataFrame:
    rows = [(10 * s, a, 0.4 * s + a, 0.1 * s) for a in range(1, n_agents + 1) for s in range(steps)]
    return pd.DataFrame(rows, columns=["frame", "agent_id", "x", "y"])


def _csv(tmp_path: Path, table: pd.DataFrame) -> Path:
    path = tmp_path / "tracks.csv"
    table.to_csv(path, index=False)
    return path


def _parquet(tmp_path: Path, table: pd.DataFrame | pa.Table) -> Path:
    path = tmp_path / "tracks.parquet"
    pq.write_table(table if isinstance(table, pa.Table) else pa.Table.from_pandas(table, preserve_index=False), path)
    return path


def _with(column: str, row: int, value: object, dtype: object = object) -> pd.DataFrame:
    table = _tracks()
    table[column] = table[column].astype(dtype)
    table.loc[row, column] = value
    return table


def _csv_text(tmp_path: Path, column: int, text: str) -> Path:
    """tracks.csv with field ``column`` of line 5 (table row 3) written as ``text``."""
    path = _csv(tmp_path, _tracks())
    lines = path.read_text().splitlines()
    fields = lines[4].split(",")
    fields[column] = text
    lines[4] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    return path


TRACK_CASES = [
    # (id, make the file, message, where)
    ("csv_neighbour_1e19", lambda p: _csv(p, _with("x", 3, 1e19, float)), "x 1e+19 m is outside the world bound of ±10000 m (data.eth_ucy.limits.world_bound_m)", "tracks.csv:5:"),
    ("csv_neighbour_1e30", lambda p: _csv(p, _with("y", 3, -1e30, float)), "y -1e+30 m is outside the world bound", "tracks.csv:5:"),
    ("csv_beyond_float32", lambda p: _csv(p, _with("x", 3, 1e300, float)), "x 1e+300 m is outside the world bound", "tracks.csv:5:"),
    ("csv_teleport", lambda p: _csv(p, _with("x", 3, 500.0, float)), "faster than data.eth_ucy.limits.max_speed_mps = 15", "tracks.csv:5:"),
    ("csv_agent_fraction", lambda p: _csv_text(p, 1, "1.5"), "agent_id '1.5' is not an integer", "tracks.csv:5:"),
    ("csv_agent_beyond_int64", lambda p: _csv_text(p, 1, "9223372036854775808"), "agent_id '9223372036854775808' is outside the int64 range", "tracks.csv:5:"),
    ("csv_agent_1e30", lambda p: _csv_text(p, 1, "1e30"), "agent_id '1e30' is not an integer", "tracks.csv:5:"),
    ("csv_frame_text", lambda p: _csv_text(p, 0, "30a"), "frame '30a' is not an integer", "tracks.csv:5:"),
    ("csv_frame_empty", lambda p: _csv_text(p, 0, ""), "frame '' is not an integer", "tracks.csv:5:"),
    ("parquet_float_agent_fraction", lambda p: _parquet(p, _with("agent_id", 3, 1.5, float)), "agent_id 1.5 is not an integer", "tracks.parquet:"),
    ("parquet_float_agent_1e30", lambda p: _parquet(p, _with("agent_id", 3, 1e30, float)), "agent_id 1e+30 is outside the int64 range", "tracks.parquet:"),
    ("parquet_float_frame_nan", lambda p: _parquet(p, _with("frame", 3, np.nan, float)), "frame nan is not an integer", "tracks.parquet:"),
    ("parquet_uint64_agent", lambda p: _parquet(p, _with("agent_id", 3, 2**63, np.uint64)), "agent_id 9223372036854775808 is outside the int64 range", "tracks.parquet:"),
    ("parquet_string_agent", lambda p: _parquet(p, _with("agent_id", 3, "7a", str)), "agent_id '7a' is not an integer", "tracks.parquet:"),
    ("parquet_neighbour_1e19", lambda p: _parquet(p, _with("x", 3, 1e19, float)), "x 1e+19 m is outside the world bound", "tracks.parquet:"),
]


@pytest.mark.parametrize(("make", "message", "where"), [c[1:] for c in TRACK_CASES], ids=[c[0] for c in TRACK_CASES])
def test_predict_tracks_reject_hostile_values(tmp_path: Path, monkeypatch, make, message, where) -> None:
    path = make(tmp_path)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError) as error:
        read_tracks(Path(path.name), DATA_CFG)
    assert str(error.value).startswith(where) and message in str(error.value), str(error.value)


def test_predict_tracks_keep_exact_ids(tmp_path: Path) -> None:
    table = _tracks()
    table["agent_id"] = table.agent_id.map({1: 2**53, 2: 2**53 + 1, 3: 2**63 - 1})
    for path in (_csv(tmp_path, table), _parquet(tmp_path, table), _parquet(tmp_path, table.astype({"agent_id": str}))):
        tracks = read_tracks(path, DATA_CFG)
        assert tracks.agent_id.dtype == np.int64 and set(tracks.agent_id) == {2**53, 2**53 + 1, 2**63 - 1}, path


@pytest.mark.parametrize("value", ["1e19", "1e30", "1e300"])
def test_predict_command_rejects_a_far_neighbour(user_tracks: Path, capsys, value: str) -> None:  # noqa: F811
    """The command itself, before any network loads: one line naming the line, exit code 2."""
    lines = Path("tracks.csv").read_text().splitlines(keepends=True)
    frame, agent, _, y = lines[6].split(",")
    lines[6] = ",".join([frame, agent, value, y])
    Path("tracks.csv").write_text("".join(lines))
    args = ["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "out/pred.parquet"]
    fails_with(capsys, lambda: cli_main(args), "is outside the world bound of ±10000 m (data.eth_ucy.limits.world_bound_m)", "tracks.csv:7:")
    no_files_under("out")


def test_frames_further_apart_than_int64_differences(tiny_project: Path, capsys) -> None:
    """Two frames each within int64 but 2**63 apart: their difference would wrap around."""
    lines = ETH_TEST.read_text().splitlines(keepends=True)
    lines[0] = f"-9223372036854775800\t{lines[0].split(chr(9), 1)[1]}"
    lines[1] = f"9223372036854775800\t{lines[1].split(chr(9), 1)[1]}"
    ETH_TEST.write_text("".join(lines))
    fails_with(capsys, lambda: run_stage(ingest_stage.main, ["--dataset", "eth_ucy"]), "is too far from frame -9223372036854775800", f"{ETH_TEST}:2:")
