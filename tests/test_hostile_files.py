"""Hostile input files, second pass (issue 37): the bundled data's own files, copied and damaged.

SDD's side files in another layout or shape (class 1), files larger than memory (class 3, sparse: no
disk), YAML whose aliases expand without bound (class 4), booleans where numbers belong (class 7), and
characters that ``str.splitlines`` takes for line ends (class 8); predict's CSV as a hostile user writes it,
the MLflow model's tables and params, and conf/ interpolations and override syntax (class 9, issue 37 c).
Each case: one ``error:`` line naming the file (and line), exit code 2, nothing written, in bounded time (an
alarm fails a hang).
"""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from mlflow.exceptions import MlflowException

from conftest import REPO, own
from pipeline import compose as compose_stage
from pipeline import ingest as ingest_stage
from potential_field.cli import main as cli_main
from potential_field.config import LINE_BREAKS, MAX_YAML_NODES, run_stage
from potential_field.errors import InputError
from potential_field.paths import MAX_INPUT_BYTES, readable_file
from potential_field.prediction.mlflow_model import FoldModel, prediction_config
from potential_field.prediction.user_tracks import LINE, Scene, check_tracks, read_tracks
from test_reliability import fails_with, no_files_under
from test_scene_checks import ETH_H, ETH_TEST, H_SDD  # ETH_TEST: the first split file ingest reads

SCALES = Path("data/raw/sdd/estimated_scales.yaml")
DATASET_YAML = Path("data/raw/zara_generic/dataset.yaml")
ZARA01_CSV = Path("data/raw/zara_generic/zara01/tracks.csv")
ZARA02_PARQUET = Path("data/raw/zara_generic/zara02/tracks.parquet")
pytestmark = pytest.mark.usefixtures("deadline")  # every case ends in bounded time: a hang fails the test


def _edit(path: Path, change: Callable[[str], str]) -> None:
    """Rewrite a bundled file's own copy (bytes as they are: H_SDD.txt ends its lines in CRLF)."""
    path.write_bytes(change(own(path).read_bytes().decode()).encode())


def _line(number: int, change: Callable[[str], str]) -> Callable[[str], str]:
    """A change of line ``number`` (1-based) only, its line end kept."""

    def changed(text: str) -> str:
        lines = text.split("\n")
        lines[number - 1] = change(lines[number - 1])
        return "\n".join(lines)

    return changed


def _field(number: int, index: int, value: str, sep: str = "\t") -> Callable[[str], str]:
    """Field ``index`` of line ``number`` set to ``value``."""
    return _line(number, lambda line: sep.join(value if i == index else f for i, f in enumerate(line.split(sep))))


def _ingest(dataset: str) -> Callable[[], None]:
    return lambda: run_stage(ingest_stage.main, ["--dataset", dataset])


# --- class 1: SDD's side files in another layout or shape ----------------------------------------

SIDE_CASES = [
    # (id, dataset, file, change, where, message)
    ("h_sdd_spaces_for_tabs", "sdd_trajnet", H_SDD, lambda t: t.replace("\t", " "), f"{H_SDD}:1:",
     "expected a tab-separated header naming the columns File, Version, Ratio, found 'File Dataset Nr Version"),
    ("h_sdd_without_ratio_column", "sdd_trajnet", H_SDD, lambda t: re.sub(r"\t[^\t\r\n]*(\r?)$", r"\1", t, flags=re.M), f"{H_SDD}:1:",
     "expected a tab-separated header naming the columns File, Version, Ratio, found 'File\\tDataset"),
    ("h_sdd_short_row", "sdd_trajnet", H_SDD, _line(3, lambda line: "\t".join(line.split("\t")[:3])), f"{H_SDD}:3:",
     "expected 13 tab-separated columns, found 3"),
    ("scales_a_list", "sdd_raw", SCALES, lambda t: "- 0.04\n- 0.05\n", f"{SCALES}:",
     "scales file must map scene -> video -> {scale: meters per pixel}"),
    ("scales_scene_a_list", "sdd_raw", SCALES, lambda t: "extra:\n- 0.04\n" + t, f"{SCALES}:2:",
     "extra: must map videos to {scale: ...} (scene -> video -> {scale: meters per pixel}), found a list"),
    ("scales_video_a_number", "sdd_raw", SCALES, lambda t: t.replace("   video0:\n      scale: 0.038392063\n      certainty: 1.0\n", "   video0: 0.038392063\n", 1),
     f"{SCALES}:2:", "bookstore/video0: must be {scale: ...}, found '0.038392063'"),
    ("scales_entry_without_scale", "sdd_raw", SCALES, lambda t: t.replace("      scale: 0.038392063\n", "", 1), f"{SCALES}:3:",
     "bookstore/video0: must be {scale: ...}, found a mapping without scale"),
    ("scales_text", "sdd_raw", SCALES, lambda t: t.replace("scale: 0.038392063", "scale: abc", 1), f"{SCALES}:3:",
     "bookstore/video0: scale must be a positive number, found 'abc'"),
]


@pytest.mark.parametrize(("dataset", "path", "change", "where", "message"), [c[1:] for c in SIDE_CASES], ids=[c[0] for c in SIDE_CASES])
def test_sdd_side_files_in_another_layout(real_project: Path, capsys, dataset, path, change, where, message) -> None:
    """Before: an IndexError (H_SDD.txt not tab-separated) or an AttributeError (a scene mapping to a list)."""
    _edit(path, change)
    fails_with(capsys, _ingest(dataset), message, where)
    no_files_under("data/trajectories")


# --- class 3: files larger than memory (sparse: they cost no disk) -------------------------------

TOO_LARGE = "is 1.0 GiB, larger than the 1 GiB an input file may be (potential_field.paths.MAX_INPUT_BYTES: readers hold a whole file in memory)"
LARGE_INPUTS = [
    # (role, dataset, path)
    ("eth_split_file", "eth_ucy", ETH_TEST),  # the fold copies' hash reads it first
    ("eth_homography", "eth_ucy", ETH_H),
    ("eth_image", "eth_ucy", Path("data/raw/eth_ucy/eth/reference.png")),
    ("params_yaml", "eth_ucy", Path("params.yaml")),
    ("trajnet_split_file", "sdd_trajnet", Path("data/raw/sdd/trajnet_split/train/bookstore_0.txt")),
    ("h_sdd", "sdd_trajnet", H_SDD),
    ("raw_annotations", "sdd_raw", Path("data/raw/sdd/raw/deathCircle/video2/annotations.txt")),
    ("estimated_scales", "sdd_raw", SCALES),
    ("dataset_yaml", "zara_generic", DATASET_YAML),
    ("generic_csv", "zara_generic", ZARA01_CSV),
    ("generic_parquet", "zara_generic", ZARA02_PARQUET),
]


def _sparse(path: Path, size: int = MAX_INPUT_BYTES + 1) -> None:
    """``path`` (its own copy) extended to ``size`` bytes without writing them: a hole, no disk."""
    os.truncate(own(path), size)


@pytest.mark.parametrize(("dataset", "path"), [i[1:] for i in LARGE_INPUTS], ids=[i[0] for i in LARGE_INPUTS])
def test_an_input_larger_than_the_limit_is_refused_before_it_is_read(real_project: Path, capsys, dataset: str, path: Path) -> None:
    _sparse(path)
    fails_with(capsys, _ingest(dataset), TOO_LARGE, f"{path}:")
    no_files_under("data/trajectories")


def test_predicts_inputs_are_bounded_too(real_project: Path, capsys) -> None:
    """--tracks, and --homography of your own scene."""
    _tracks_of(ETH_TEST).to_csv("tracks.csv", index=False)
    _sparse(Path("tracks.csv"))
    fails_with(capsys, lambda: cli_main(["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "out/p.csv"]), TOO_LARGE, "tracks.csv:")
    _tracks_of(ETH_TEST).to_csv("tracks.csv", index=False)
    shutil.copy(REPO / ETH_H, "H.txt")
    _sparse(Path("H.txt"))
    own_scene = ["--image", "data/raw/eth_ucy/eth/reference.png", "--homography", "H.txt", "--fold", "eth"]
    fails_with(capsys, lambda: cli_main(["predict", "--tracks", "tracks.csv", *own_scene, "--out", "out/p.csv"]), TOO_LARGE, "H.txt:")
    no_files_under("out")


def test_the_size_limit_is_inclusive(tmp_path: Path) -> None:
    path = tmp_path / "huge.txt"
    path.write_text("x\n")
    _sparse(path, MAX_INPUT_BYTES)
    assert readable_file(path) == path
    _sparse(path, MAX_INPUT_BYTES + 1)
    with pytest.raises(InputError, match=re.escape(TOO_LARGE)):
        readable_file(path)


# --- class 4: YAML whose aliases expand without bound ("billion laughs") --------------------------


def _laughs(text: str) -> tuple[str, int]:
    """``text`` with nine keys appended, each a list of ten aliases of the one above: 10^9 strings. Returns
    the text and the line of the first list past `MAX_YAML_NODES` nodes (l4: 111,111)."""
    assert MAX_YAML_NODES == 100_000  # the line below follows from it
    bomb = "l0: &a0 [" + ", ".join(["lol"] * 10) + "]\n" + "".join(f"l{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]\n" for i in range(1, 9))
    text = text if text.endswith("\n") else text + "\n"
    return text + bomb, text.count("\n") + 5


EXPANDS = f"has more than {MAX_YAML_NODES} YAML nodes with its aliases expanded (potential_field.config.MAX_YAML_NODES)"
YAML_FILES = [
    # (role, file, the command that reads it)
    ("params_yaml", Path("params.yaml"), _ingest("eth_ucy")),
    ("conf_file", Path("conf/eval/default.yaml"), lambda: run_stage(compose_stage.main, ["--out", "composed.yaml"])),
    ("estimated_scales", SCALES, _ingest("sdd_raw")),
    ("dataset_yaml", DATASET_YAML, _ingest("zara_generic")),
]


@pytest.mark.parametrize(("path", "command"), [f[1:] for f in YAML_FILES], ids=[f[0] for f in YAML_FILES])
def test_yaml_that_expands_without_bound_is_refused(real_project: Path, capsys, path: Path, command: Callable[[], None]) -> None:
    """Before: OmegaConf (params.yaml, conf/ through Hydra) walked the 10^9 values for ever; now the
    composed nodes are counted first, in milliseconds."""
    shutil.copytree(REPO / "conf", "conf")
    line = 0

    def bomb(text: str) -> str:
        nonlocal line
        text, line = _laughs(text)
        return text

    _edit(path, bomb)
    before = Path("params.yaml").read_bytes()
    fails_with(capsys, command, EXPANDS, f"{path}:{line}:")
    assert Path("params.yaml").read_bytes() == before and not Path("composed.yaml").exists()
    no_files_under("data/trajectories")


@pytest.mark.parametrize(
    ("change", "where", "message"),
    [
        (lambda t: t + "loop: &loop [1, *loop]\n", "params.yaml:{last}:", "an alias names a node that contains it (the document would never end)"),
        (lambda t: t + "deep: " + "[" * 5000 + "]" * 5000 + "\n", "params.yaml:", "nested too deeply to read"),
        (lambda t: "a: &a [" + ", ".join(["x"] * 20_000) + "]\n" + "".join(f"b{i}: *a\n" for i in range(5)) + t, "params.yaml:", EXPANDS),
    ],
    ids=["alias_inside_itself", "nested_too_deeply", "many_aliases_of_a_long_list"],
)
def test_other_unbounded_yaml(real_project: Path, capsys, change, where: str, message: str) -> None:
    _edit(Path("params.yaml"), change)
    last = Path("params.yaml").read_text().count("\n")
    fails_with(capsys, _ingest("eth_ucy"), message, where.format(last=last))


def test_the_real_conf_with_its_merge_keys_composes(real_project: Path) -> None:
    """conf/profile/default.yaml shares a transfer pair through an anchor and merge keys: well inside the bound."""
    shutil.copytree(REPO / "conf", "conf")
    run_stage(compose_stage.main, ["--out", "composed.yaml"])
    assert Path("composed.yaml").read_text() == (REPO / "params.yaml").read_text()


# --- class 7: a boolean is not a number -----------------------------------------------------------


def _parquet_with_boolean_x(path: Path) -> None:
    table = pq.read_table(own(path))
    pq.write_table(table.set_column(table.schema.get_field_index("x"), "x", pa.array(table["x"].to_numpy() > 5.0)), path)


def _first(old: str, new: str) -> Callable[[str], str]:
    return lambda text: text.replace(old, new, 1)


BOOLEAN_CASES = [
    # (id, dataset, file, change (None: a function of the file), where, message)
    ("eth_split_file", "eth_ucy", ETH_TEST, _field(3, 2, "True"), f"{ETH_TEST}:3:", "non-numeric x 'True'"),
    ("generic_csv", "zara_generic", ZARA01_CSV, _field(3, 2, "True", ","), f"{ZARA01_CSV}:3:", "non-numeric x 'True'"),
    ("generic_parquet", "zara_generic", ZARA02_PARQUET, None, f"{ZARA02_PARQUET}:", "column x has type bool, need a number type"),
    ("h_sdd_ratio", "sdd_trajnet", H_SDD, _line(2, lambda line: line.replace("0.03976968", "True")), f"{H_SDD}:2:", "Ratio 'True' is not a number"),
    ("homography", "eth_ucy", ETH_H, _first("4.3436968304e-03", "True"), f"{ETH_H}:", "homography is not numeric"),
    ("estimated_scale", "sdd_raw", SCALES, _first("scale: 0.038392063", "scale: true"), f"{SCALES}:3:",
     "bookstore/video0: scale must be a positive number, found True"),
    ("dataset_yaml", "zara_generic", DATASET_YAML, _first("seconds_per_step: 0.04", "seconds_per_step: true"), f"{DATASET_YAML}:3:",
     "key 'seconds_per_step' must be a positive number, found True"),
    ("params_number", "eth_ucy", Path("params.yaml"), _first("seconds_per_step: 0.4", "seconds_per_step: true"), "params.yaml:",
     "data.eth_ucy.seconds_per_step: must be a valid number, found True"),
    ("params_choice", "eth_ucy", Path("params.yaml"), _first("stem_stride: 2", "stem_stride: true"), "params.yaml:",
     "model.env.stem_stride: must be a valid integer, found True"),  # a Literal[1, 2] took true for 1
]


@pytest.mark.parametrize(("dataset", "path", "change", "where", "message"), [c[1:] for c in BOOLEAN_CASES], ids=[c[0] for c in BOOLEAN_CASES])
def test_a_boolean_is_not_a_number(real_project: Path, capsys, dataset, path, change, where, message) -> None:
    """Before: ``scale: true`` read as 1.0 m/px, ``stem_stride: true`` as 1."""
    if change is None:
        _parquet_with_boolean_x(path)
    else:
        _edit(path, change)
    fails_with(capsys, _ingest(dataset), message, where)
    no_files_under("data/trajectories")


def _tracks_of(split_file: Path) -> pd.DataFrame:
    """A real split file as ``predict``'s tracks (frame, agent_id, x, y)."""
    table = pd.read_csv(REPO / split_file, sep="\t", header=None, names=["frame", "agent_id", "x", "y"])
    return table.astype({"frame": int, "agent_id": int})


def test_predict_refuses_boolean_coordinates(real_project: Path, capsys) -> None:
    """A CSV column of True/False and a Parquet bool column were read as 0 and 1 m; so were a DataFrame's
    Python booleans (the MLflow model's input)."""
    tracks = _tracks_of(ETH_TEST)
    tracks.assign(x=tracks.x > 5.0).to_csv("tracks.csv", index=False)
    run = ["predict", "--scene", "eth", "--out", "out/p.csv", "--tracks"]
    fails_with(capsys, lambda: cli_main([*run, "tracks.csv"]), "x True is a boolean, not a number", "tracks.csv:2:")
    tracks.assign(y=tracks.y > 5.0).to_parquet("tracks.parquet")
    fails_with(capsys, lambda: cli_main([*run, "tracks.parquet"]), "y False is a boolean, not a number", "tracks.parquet:")
    no_files_under("out")
    mixed = tracks.astype({"x": object})
    mixed.loc[3, "x"] = True
    data_cfg = {"limits": {"world_bound_m": 1e4, "max_speed_mps": 15.0}, "seconds_per_step": 0.4, "frames_per_step": 10}
    with pytest.raises(InputError, match=r"^model_input: x True is a boolean, not a number$"):
        check_tracks(mixed, data_cfg, "eth_ucy", Path("model_input"), None)


def test_predict_refuses_a_parquet_field_given_twice(real_project: Path, capsys) -> None:
    """Before: `cannot read tracks (Multiple matches for FieldRef.Name(x) in ...)`, Arrow's internals; the CSV
    path named the column."""
    table = pa.Table.from_pandas(_tracks_of(ETH_TEST), preserve_index=False)
    pq.write_table(table.append_column("x", table["x"]), "tracks.parquet")
    run = ["predict", "--scene", "eth", "--out", "out/p.csv", "--tracks", "tracks.parquet"]
    fails_with(capsys, lambda: cli_main(run), "column x appears 2 times; give each of frame, agent_id, x, y once", "tracks.parquet:")
    no_files_under("out")


# --- class 8: lines are counted on "\n" only --------------------------------------------------------

LINE_ENDS = ["\x0b", "\x0c", "\x1c", "\x1d", "\x1e", "\x85", "\u2028", "\u2029"]  # str.splitlines ends a line at each


def _after(text: str, char: str) -> Callable[[str], str]:
    return lambda line: line.replace(text, text + char, 1)


@pytest.mark.parametrize("char", LINE_ENDS, ids=[f"{ord(c):#06x}" for c in LINE_ENDS])
def test_line_numbers_count_newlines_only(real_project: Path, capsys, char: str) -> None:
    """The character inside an early line (as white space between fields, or at its end) leaves the line
    of a later error as editors and ``wc -l`` number it; splitlines counted one line more for each."""
    split_file = _line(5, _after("\t", char))
    _edit(ETH_TEST, lambda t: _field(10, 2, "abc")(_line(3, lambda line: line + char)(split_file(t))))
    fails_with(capsys, _ingest("eth_ucy"), "non-numeric x 'abc'", f"{ETH_TEST}:10:")
    _edit(H_SDD, lambda t: _line(4, lambda line: line.replace("0.03770837", "abc"))(_line(2, _after("Gates", char))(t)))
    fails_with(capsys, _ingest("sdd_trajnet"), "Ratio 'abc' is not a number", f"{H_SDD}:4:")
    _edit(ZARA01_CSV, lambda t: _field(10, 2, "abc", ",")(_line(3, lambda line: line + char)(t)))
    fails_with(capsys, _ingest("zara_generic"), "non-numeric x 'abc'", f"{ZARA01_CSV}:10:")


@pytest.mark.parametrize("char", LINE_ENDS, ids=[f"{ord(c):#06x}" for c in LINE_ENDS])
def test_yaml_line_numbers_count_newlines_only(real_project: Path, capsys, char: str) -> None:
    """PyYAML refuses the control characters; it ends a line at \\x85, \\u2028 and \\u2029 too, so inside a
    comment it read the rest of the line as YAML (here a key, ``x: y``) and counted the lines after it one
    apart from an editor: these are refused too, naming the file's own line, in every YAML file read."""
    params = Path("params.yaml").read_bytes()
    _edit(Path("params.yaml"), _line(20, lambda line: line + f" # a note{char}x: y"))
    if char in "\x85\u2028\u2029":
        fails_with(capsys, _ingest("eth_ucy"), f"a {LINE_BREAKS[char]}, which PyYAML reads as a line end (the rest of a comment as YAML) and "
                   "editors do not; remove it, or write it escaped in a double-quoted string", "params.yaml:20:")  # fmt: skip
        Path("params.yaml").write_bytes(params)
        _edit(SCALES, _line(5, lambda line: line + f" # was 0.04{char}scale: 1.0"))
        fails_with(capsys, _ingest("sdd_raw"), f"a {LINE_BREAKS[char]}, which PyYAML reads", f"{SCALES}:5:")
    else:
        fails_with(capsys, _ingest("eth_ucy"), f"unacceptable character #x{ord(char):04x} (special characters are not allowed)", "params.yaml:20:")


YAML_CASES = [
    # (id, dataset, file, change, where, message): a ConstructorError traceback, or (a key twice) the last value taken silently
    ("scales_python_object", "sdd_raw", SCALES, _first("scale: 0.038392063", "scale: !!python/object/apply:os.system ['true']"), f"{SCALES}:3:",
     "a YAML tag (!!python/object/apply:os.system): project YAML files hold plain values, no tags"),
    ("scales_local_tag", "sdd_raw", SCALES, _first("scale: 0.038392063", "scale: !metres 0.038392063"), f"{SCALES}:3:", "a YAML tag (!metres)"),
    ("scales_video_twice", "sdd_raw", SCALES, _first("   video1:\n", "   video0:\n      scale: 0.5\n   video1:\n"), f"{SCALES}:5:",
     "key 'video0' is given twice in one mapping (first on line 2)"),
    ("dataset_yaml_tag", "zara_generic", DATASET_YAML, _first("seconds_per_step: 0.04", "seconds_per_step: !!float 0.04"), f"{DATASET_YAML}:3:",
     "a YAML tag (!!float): project YAML files hold plain values, no tags"),
    ("dataset_yaml_key_twice", "zara_generic", DATASET_YAML, lambda t: t + "units: pixels\n", f"{DATASET_YAML}:9:",
     "key 'units' is given twice in one mapping (first on line 4)"),
    ("params_yaml_tag", "eth_ucy", Path("params.yaml"), _first("seconds_per_step: 0.4", "seconds_per_step: !!float 0.4"), "params.yaml:",
     "a YAML tag (!!float)"),
]  # fmt: skip


@pytest.mark.parametrize(("dataset", "path", "change", "where", "message"), [c[1:] for c in YAML_CASES], ids=[c[0] for c in YAML_CASES])
def test_yaml_tags_and_keys_given_twice_are_refused(real_project: Path, capsys, dataset, path, change, where, message) -> None:
    """Every YAML file the project reads is composed by one loader (`config.parse_yaml`), which refuses any tag
    (nothing of a file is ever constructed as a Python object) and a key given twice in one mapping."""
    _edit(path, change)
    fails_with(capsys, _ingest(dataset), message, where)
    no_files_under("data/trajectories")


# --- class 9: predict's tracks as a hostile user writes them (issue 37 c) ------------------------


def _tracks_csv_lines() -> list[str]:
    """tracks.csv of the real ETH test file's first 60 rows, as lines (header: line 1)."""
    _tracks_of(ETH_TEST).head(60).to_csv("tracks.csv", index=False)
    return Path("tracks.csv").read_text().splitlines(keepends=True)


def _blank_lines_then(lines: list[str], number: int, line: str) -> str:
    """Two blank lines and one of spaces after line 3, then ``line`` in place of the file's line ``number``
    (counted with the three inserted): pandas skipped the three and named line ``number - 3``."""
    spaced = [*lines[:3], "\n", "\n", "   \t \n", *lines[3:]]
    spaced[number - 1] = line
    return "".join(spaced)


def _one_more_field(lines: list[str]) -> str:
    """Every data row one field longer than the header: pandas took the first column as the index and
    read agent ids as frames, x as agent ids, y as x."""
    return "".join([lines[0], *(line.rstrip("\n") + ",7\n" for line in lines[1:])])


CSV_CASES = [
    # (id, the file from the lines of a good one, the whole error line after "error: tracks.csv")
    ("blank_lines_before_a_nan", lambda ls: _blank_lines_then(ls, 13, "780,2,nan,4.0\n"), ":13: x 'nan' is not a finite number"),
    ("blank_lines_crlf", lambda ls: _blank_lines_then(ls, 13, "780,2,nan,4.0\n").replace("\n", "\r\n"), ":13: x 'nan' is not a finite number"),
    ("blank_lines_before_a_short_row", lambda ls: _blank_lines_then(ls, 10, "780,2,4.0\n"), ":10: expected 4 columns, found 3"),
    ("blank_lines_before_an_extra_field", lambda ls: _blank_lines_then(ls, 10, "780,2,4.0,1.0,9\n"), ":10: expected 4 columns, found 5"),
    ("blank_lines_before_a_duplicate_row", lambda ls: _blank_lines_then(ls, 12, ls[5]), ":12: duplicate row for frame 810, agent 1"),
    ("blank_lines_before_a_fast_step", lambda ls: _blank_lines_then(ls, 40, ls[36].rsplit(",", 2)[0] + ",40.0,40.0\n"),
     ":40: agent 5 moves 52.5 m in 0.4 s since line 35 (131.4 m/s), faster than data.eth_ucy.limits.max_speed_mps = 15"),
    ("blank_lines_before_an_off_grid_frame", lambda ls: _blank_lines_then(ls, 9, "785,99,8.0,5.0\n"), ":9: frame 785 is off the grid of 10 frames per step ending at frame 940"),
    ("lone_carriage_return", lambda ls: "".join([*ls[:3], ls[3].rstrip("\n") + "\r" + ls[4], *ls[5:]]),
     ":4: a carriage return (\\r) inside the line; lines end at \\n or \\r\\n"),
    ("quote_open_to_the_next_line", lambda ls: "".join([*ls[:3], '780,"2\n', '",4.0,1.0\n', *ls[3:]]), ":4: a quoted field runs past the end of the line (a quote left open)"),
    ("every_row_one_field_more", _one_more_field, ":2: expected 4 columns, found 5"),
    ("a_column_twice", lambda ls: "".join([ls[0].rstrip("\n") + ",x\n", *(line.rstrip("\n") + ",0.5\n" for line in ls[1:])]),
     ": column x appears 2 times; give each of frame, agent_id, x, y once"),
    ("blank_lines_only", lambda ls: "\n\n  \n", ": tracks file has no data rows"),
    ("zero_bytes", lambda ls: "", ": tracks file has no data rows"),
]


@pytest.mark.parametrize(("change", "error"), [c[1:] for c in CSV_CASES], ids=[c[0] for c in CSV_CASES])
def test_predict_names_the_csv_line_an_editor_shows(real_project: Path, capsys, change: Callable[[list[str]], str], error: str) -> None:
    """Lines are counted on "\\n" (``read_csv_text``); before, pandas dropped blank lines from its count and
    split at a lone "\\r", so each later error named an earlier line; a quote left open swallowed the next
    line, and one field too many on every row shifted the columns."""
    Path("tracks.csv").write_bytes(change(_tracks_csv_lines()).encode())
    line = fails_with(capsys, lambda: cli_main(["predict", "--tracks", "tracks.csv", "--scene", "eth", "--out", "out/p.csv"]), "", "tracks.csv")
    assert line == f"error: tracks.csv{error}"
    no_files_under("out")


CSV_SPELLINGS = [
    # (id, the same tracks written otherwise)
    ("byte_order_mark", lambda text: "\ufeff" + text),
    ("crlf", lambda text: text.replace("\n", "\r\n")),
    ("blank_lines_and_no_final_newline", lambda text: "\n" + text.replace("\n", "\n\n").rstrip("\n")),
    ("quoted_header_and_values", lambda text: "\n".join(",".join(f'"{f}"' for f in line.split(",")) for line in text.splitlines()) + "\n"),
    ("spaces_around_fields", lambda text: text.replace(",", " , ")),
    ("an_extra_column", lambda text: "".join(line + (",agent_type\n" if i == 0 else ",Pedestrian\n") for i, line in enumerate(text.splitlines()))),
]


@pytest.mark.parametrize("spell", [s[1] for s in CSV_SPELLINGS], ids=[s[0] for s in CSV_SPELLINGS])
def test_other_spellings_of_a_csv_read_the_same_tracks(real_project: Path, real_params: dict, spell: Callable[[str], str]) -> None:
    _tracks_csv_lines()
    plain = read_tracks(Path("tracks.csv"), real_params["data"]["eth_ucy"]).drop(columns=LINE)
    Path("other.csv").write_bytes(spell(Path("tracks.csv").read_text()).encode())
    pd.testing.assert_frame_equal(read_tracks(Path("other.csv"), real_params["data"]["eth_ucy"]).drop(columns=LINE), plain)


def _model(real_params: dict) -> FoldModel:
    """The MLflow model of fold eth, without networks: every check runs before they would."""
    model = FoldModel()
    model.dataset, model.config, model.networks = "eth_ucy", prediction_config(real_params, "eth_ucy"), None
    data = real_params["data"]["eth_ucy"]
    model.scene = Scene.read(Path(data["root"]) / "eth" / data["image"], Path(data["root"]) / "eth" / data["homography"], data, "eth_ucy")
    return model


def _x_at_row_3(tracks: pd.DataFrame, value: object) -> pd.DataFrame:
    tracks = tracks.astype({"x": object})
    tracks.at[3, "x"] = value
    return tracks


MODEL_CASES = [
    # (id, model_input from the real tracks, params, the error)
    ("a_column_twice", lambda t: pd.concat([t, t[["x"]]], axis=1), {}, "model_input: column x appears 2 times; give each of frame, agent_id, x, y once"),
    ("not_a_dataframe", lambda t: t.to_dict("list"), {}, "model_input: tracks must be a pandas DataFrame with columns frame, agent_id, x, y, found a dict"),
    ("frames_as_durations", lambda t: t.assign(frame=t.frame.to_numpy().astype("timedelta64[s]")), {}, "model_input: column frame holds timedelta64[s] values, need integers"),
    ("complex_x", lambda t: t.assign(x=t.x + 1j), {}, f"model_input: x {complex(_tracks_of(ETH_TEST).x[0] + 1j)} is a complex number, not a real one"),
    ("x_an_integer_beyond_float64", lambda t: _x_at_row_3(t, -(10**400)), {}, "model_input: x is an integer of 401 digits, beyond float64"),
    ("k_a_fraction", lambda t: t, {"k": 1.5}, "params.k: must be an integer, found 1.5"),
    ("k_text", lambda t: t, {"k": "abc"}, "params.k: must be an integer, found 'abc'"),
    ("k_a_boolean", lambda t: t, {"k": True}, "params.k: must be an integer, found True"),
    ("seed_text", lambda t: t, {"seed": "x"}, "params.seed: must be an integer, found 'x'"),
]


@pytest.mark.parametrize(("make", "params", "error"), [c[1:] for c in MODEL_CASES], ids=[c[0] for c in MODEL_CASES])
def test_the_mlflow_model_refuses_a_bad_table_in_one_line(real_project: Path, real_params: dict, make, params: dict, error: str) -> None:
    """Before: an AttributeError (a column twice, no DataFrame), a TypeError (durations), an OverflowError (an
    integer x beyond float64), a ValueError (``k`` as text); a complex x lost its imaginary part and ``k=1.5``
    drew one sample. The model raises MLflow's own kind of bad input, which `mlflow models serve` answers with
    a 400 (tests/test_serving.py), its message the command's error line."""
    with pytest.raises(MlflowException) as raised:
        _model(real_params).predict(None, make(_tracks_of(ETH_TEST)), params)
    assert raised.value.message == f"error: {error}"
    assert raised.value.error_code == "INVALID_PARAMETER_VALUE"


NOT_FINITE = ["nan", "NaN", "-nan", "n/a", "NA", "null", "None", "#N/A", "1.#QNAN", "", "inf", "Infinity", "-inf", "INF", "1e309", "1.#INF", "9" * 400]


@pytest.mark.parametrize("spelling", NOT_FINITE, ids=[s[:12] or "empty" for s in NOT_FINITE])
def test_nan_and_inf_in_any_spelling_are_refused(real_project: Path, real_params: dict, spelling: str) -> None:
    """The message shows the text as the file holds it (pandas turned most of these into nan or inf first)."""
    lines = _tracks_csv_lines()
    lines[5] = lines[5].split(",")[0] + f",1,{spelling},4.0\n"
    Path("tracks.csv").write_text("".join(lines))
    with pytest.raises(InputError) as raised:
        read_tracks(Path("tracks.csv"), real_params["data"]["eth_ucy"])
    assert str(raised.value) == f"tracks.csv:6: x {spelling!r} is not a finite number"


# --- class 9: interpolations and override syntax given to `make params` (issue 37 c) -------------


def _expanding(levels: int) -> list[str]:
    """Overrides of ``levels`` lists, each ten interpolations of the one above: 10^levels values once resolved."""
    refs = lambda i: "[" + ",".join([f"${{l{i - 1}}}"] * 10) + "]"  # noqa: E731
    return ["+l0=[" + ",".join(["1"] * 10) + "]", *(f"+l{i}={refs(i)}" for i in range(1, levels))]


COMPOSE_CASES = [
    # (id, overrides, the whole error line)
    ("interpolation_of_itself", ["+x=${x}"], "error: conf: x: Recursive interpolation detected"),
    ("interpolation_cycle", ["eval.seed=${eval.k_samples}", "eval.k_samples=${eval.seed}"], "error: conf: eval.k_samples: Recursive interpolation detected"),
    ("interpolation_of_its_parent", ["+a=[${a}]"], "error: conf: a[0]: Interpolation to parent node detected"),
    ("missing_interpolation_target", ["eval.k_samples=${eval.nope}"], "error: conf: eval.k_samples: Interpolation key 'eval.nope' not found"),
    ("unknown_resolver", ["eval.k_samples=${nope:1}"], "error: conf: eval.k_samples: Unsupported interpolation type nope"),
    ("chain_to_a_bad_value", ["eval.k_samples=${eval.seed}"], "error: conf: eval.k_samples: must be greater than or equal to 1, found 0"),
    ("long_chain", [*(f"+c{i}=${{c{i + 1}}}" for i in range(150)), "+c150=1"],
     "error: conf: c0: interpolations nested too deep to resolve (a chain past Python's recursion limit)"),
    ("group_given_a_number", ["eval=3"], "error: conf: Config group override must be a string or a list. Got int (in the overrides eval=3)"),
    ("no_key", ["=3"], "error: conf: Config group override must be a string or a list. Got int (in the overrides =3)"),
    ("an_option_argparse_does_not_know", ["-m"], "error: conf: unrecognized arguments: -m"),
    ("out_without_a_path", ["--out"], "error: conf: argument --out: expected one argument"),
    ("interpolations_expanding_to_a_million_values", _expanding(7),
     f"error: conf: the composed config has more than {MAX_YAML_NODES} nodes with its interpolations expanded (potential_field.config.MAX_YAML_NODES)"),
]


@pytest.mark.parametrize(("overrides", "error"), [c[1:] for c in COMPOSE_CASES], ids=[c[0] for c in COMPOSE_CASES])
def test_compose_refuses_bad_interpolations_in_one_line(real_project: Path, capsys, overrides: list[str], error: str) -> None:
    """Before: ``=3`` and ``eval=3`` were a ValueError traceback (exit code 1), ``-m`` argparse's usage and
    error on two lines; 10^7 values from seven override lines resolved for ever (under the deadline); the
    interpolation errors named no key."""
    shutil.copytree(REPO / "conf", "conf")
    before = Path("params.yaml").read_bytes()
    line = fails_with(capsys, lambda: run_stage(compose_stage.main, overrides), "", "conf:")
    assert line == error
    assert Path("params.yaml").read_bytes() == before
