"""Every input path is a readable regular file of a bounded size before anything opens it, and every
file one stage reads from another is what that stage writes.

A directory, a dangling symbolic link, a named pipe (FIFO), a device or a file without read
permission would otherwise give a traceback, or hang (a FIFO blocks its reader; ``/dev/zero``
never ends), deep inside whichever library reads it; a file larger than memory would end in a
MemoryError (every reader holds a whole file in memory). A file between stages (a Parquet table, a
``.npy`` shard, a checkpoint) that is truncated, foreign or of another schema would fail inside
pyarrow, numpy or torch; here it is one error naming the file, what was expected and the stage that
writes it (`stage_file`, `read_stage_table`).
"""

from __future__ import annotations

import errno
import glob
import json
import os
import stat
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from potential_field.errors import InputError

MAX_INPUT_BYTES = 2**30
"""The largest input file read (1 GiB): 250 times the largest bundled one (an SDD annotations file, 4 MB).
The readers hold a whole file in memory, and more than it: the text tables (`data.text_table`) peak
at about 28 bytes per byte of file, so a file at this limit already needs about 30 GB."""

_KINDS = (
    (stat.S_ISDIR, "is a directory, not a file"),
    (stat.S_ISFIFO, "is a named pipe (FIFO), not a regular file"),
    (stat.S_ISCHR, "is a character device, not a regular file"),
    (stat.S_ISBLK, "is a block device, not a regular file"),
    (stat.S_ISSOCK, "is a socket, not a regular file"),
)


def readable_file(path: Path, missing: str = "file is missing") -> Path:
    """``path`` itself, checked to be a regular file (through any symbolic links) this process can read.

    ``missing``: the message when nothing is there (callers say what the file is for). Anything
    else wrong is an `InputError` naming the path and what it is instead. The file is opened (and
    closed at once) to prove it is readable: that honours ACLs and read-only mounts as well as the
    mode bits, and never blocks, because only a regular file is opened, with ``O_NONBLOCK``. A file
    larger than `MAX_INPUT_BYTES` is refused before it is read (a sparse file costs no disk, yet would
    fill memory).
    """
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        if path.is_symlink():
            raise InputError(path, f"is a dangling symbolic link (to {os.readlink(path)}, which does not exist)") from None
        raise InputError(path, missing) from None
    except OSError as exc:
        raise InputError(path, _reason(exc)) from None
    for test, reason in _KINDS:
        if test(info.st_mode):
            raise InputError(path, reason)
    if not stat.S_ISREG(info.st_mode):
        raise InputError(path, "is not a regular file")
    if info.st_size > MAX_INPUT_BYTES:
        raise InputError(path, f"is {info.st_size / 2**30:.1f} GiB, larger than the {MAX_INPUT_BYTES / 2**30:g} GiB an input file may be "
                               "(potential_field.paths.MAX_INPUT_BYTES: readers hold a whole file in memory)")  # fmt: skip
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise InputError(path, _reason(exc)) from None
    try:
        if not stat.S_ISREG(os.fstat(descriptor).st_mode):  # replaced since the stat above
            raise InputError(path, "is not a regular file")
    finally:
        os.close(descriptor)
    return path


def read_text(path: Path, missing: str = "file is missing", encoding: str = "utf-8") -> str:
    """The text of the input file ``path`` (`readable_file`); bytes that are not UTF-8 are an error naming
    the line of the first one."""
    try:
        raw = readable_file(path, missing).read_bytes()
    except OSError as exc:
        raise InputError(path, f"cannot read file ({exc.strerror})") from None
    try:
        return raw.decode(encoding)
    except UnicodeDecodeError as exc:
        raise InputError(path, "not UTF-8 text", raw[: exc.start].count(b"\n") + 1) from None


def _reason(exc: OSError) -> str:
    """What an ``OSError`` from stat/open means for the user."""
    if exc.errno in (errno.EACCES, errno.EPERM):
        return "cannot be read (permission denied)"
    if exc.errno == errno.ELOOP:
        return "is a symbolic link loop"
    if exc.errno == errno.ENOTDIR:
        return "cannot be reached (a folder in its path is a file)"
    return f"cannot be read ({exc.strerror or exc})"


def glob_files(root: Path, pattern: str) -> list[Path]:
    """Sorted paths under ``root`` matching ``pattern``, dangling symbolic links included.

    ``Path.glob`` drops a dangling link whose name the pattern spells out (``.../annotations.txt``),
    so a broken file would silently vanish from the data; here it stays, for `readable_file` to report.
    """
    return sorted(Path(root) / match for match in glob.glob(pattern, root_dir=root, include_hidden=True))


# --- files another stage wrote ---------------------------------------------------------------------

_DATA_STAGES = {"trajectories": "ingest", "windows": "windows", "fields": "label", "neighbours": "neighbours", "patches": "patches"}
_DATASET_SUFFIXES = ("_rows.parquet", "_splits.json", ".parquet")  # data/trajectories/<dataset>..., data/windows/<dataset>.parquet
Stage = tuple[str, str]  # (stage, its foreach key): ("windows", "eth_ucy") is windows@eth_ucy


def _data_stage(rest: tuple[str, ...]) -> Stage | None:
    """``data/<kind>/<dataset>[...]``: ingest, windows, label, neighbours or patches of the dataset."""
    if len(rest) < 2 or rest[0] not in _DATA_STAGES:
        return None
    dataset = rest[1] if len(rest) > 2 else next((rest[1].removesuffix(s) for s in _DATASET_SUFFIXES if rest[1].endswith(s)), rest[1])
    return _DATA_STAGES[rest[0]], dataset


def _model_stage(rest: tuple[str, ...]) -> Stage | None:
    """``models/<benchmark>/<fold>/<net>.ckpt``: train of the fold; ``.../finetuned/<variant>.ckpt``: its finetune."""
    if len(rest) == 3:
        return "train", rest[1]
    if len(rest) == 4 and rest[2] == "finetuned":
        return "finetune", rest[1]
    return None


def _metrics_stage(rest: tuple[str, ...]) -> Stage | None:
    """``metrics/train/<fold>/<net>.json``: train (or finetune) of the fold; ``metrics/transfer/<pair>.json``:
    transfer of the pair; ``metrics/<benchmark>/<fold>.json``: evaluate of the fold."""
    if len(rest) == 3 and rest[0] == "train":
        return ("finetune" if rest[2] == "finetune.json" else "train"), rest[1]
    if len(rest) == 2 and rest[1].endswith(".json"):
        return ("transfer" if rest[0] == "transfer" else "evaluate"), rest[1].removesuffix(".json")
    return None


_LAYOUTS = {"data": _data_stage, "models": _model_stage, "metrics": _metrics_stage}


def writer_stage(path: str | os.PathLike[str]) -> str | None:
    """The DVC stage that writes ``path`` in the project's layout (``data/windows/eth_ucy.parquet``:
    ``windows@eth_ucy``; ``models/eth_ucy/eth/env.ckpt``: ``train@eth``), None for a path outside it.
    The seeds pipeline's ``seeds/models/<seed>/...`` and ``seeds/metrics/<seed>/...`` are its stages
    (``seeds/dvc.yaml:train@<seed>-<fold>``)."""
    parts = Path(path).parts
    for i in range(len(parts) - 2, -1, -1):  # the innermost data/, models/ or metrics/ folder of the path
        if parts[i] not in _LAYOUTS:
            continue
        seeds = parts[i] != "data" and i > 0 and parts[i - 1] == "seeds"
        found = _LAYOUTS[parts[i]](parts[i + 2 :] if seeds else parts[i + 1 :])
        if found is not None:
            return f"seeds/dvc.yaml:{found[0]}@{parts[i + 1]}-{found[1]}" if seeds else f"{found[0]}@{found[1]}"
    return None


def stage_file_error(path: str | os.PathLike[str], problem: str, line: int | None = None) -> InputError:
    """An `InputError` about a file another stage wrote: ``problem``, then the stage that writes it and
    how to rerun it (``dvc repro <stage>``), where ``path`` is in the project's layout."""
    stage = writer_stage(path)
    return InputError(path, problem if stage is None else f"{problem} (written by stage {stage}; rerun it: dvc repro {stage})", line)


@dataclass(frozen=True)
class FileFormat:
    """How a kind of file begins (and ends): enough to tell a foreign or truncated file before the
    library that parses it fails with its own traceback."""

    name: str  # "a Parquet file"
    head: bytes
    tail: bytes = b""


PARQUET = FileFormat("a Parquet file", b"PAR1", b"PAR1")
NPY = FileFormat("a .npy array", b"\x93NUMPY")
CHECKPOINT = FileFormat("a PyTorch checkpoint (a zip archive)", b"PK\x03\x04")  # torch.save's archive; never a bare pickle
JSON = FileFormat("a JSON mapping", b"")
MAX_JSON_DEPTH = 32
"""The deepest nesting of a stage's JSON file read (its containers, the outermost mapping included): a split
file nests 3 deep, a metrics file 4. Deeper is a damaged or foreign file; Python's parser, and any reader
walking the values recursively, would stop with a RecursionError."""
SPLITS = ("train", "val", "test")  # the splits of a fold in ingest's split file; val is optional (TrajNet's fold has none)


def stage_file(path: str | os.PathLike[str], file_format: FileFormat, missing: str = "is missing") -> Path:
    """``path``, a file another stage wrote: a readable regular file (`readable_file`; ``missing``: the
    message when nothing is there) that begins (and ends) as ``file_format`` does. Every problem is a
    `stage_file_error`."""
    path = Path(path)
    try:
        readable_file(path, missing)
    except InputError as exc:
        raise stage_file_error(path, exc.reason) from None
    with path.open("rb") as file:
        head = file.read(len(file_format.head))
        size = file.seek(0, os.SEEK_END)
        file.seek(max(0, size - len(file_format.tail)))
        tail = file.read()
    if size == 0:
        raise stage_file_error(path, f"is empty (0 bytes), not {file_format.name}")
    if head != file_format.head:
        raise stage_file_error(path, f"not {file_format.name}")
    if file_format.tail and (size < len(file_format.head) + len(file_format.tail) or tail != file_format.tail):
        raise stage_file_error(path, f"truncated: {file_format.name} whose end is missing (an interrupted write or copy)")
    return path


def read_stage_table(
    path: str | os.PathLike[str], schema: pa.Schema | None = None, columns: Sequence[str] | None = None,
    filters: Sequence[tuple[str, str, Any]] | None = None,
) -> pa.Table:  # fmt: skip
    """The Parquet table another stage wrote at ``path`` (``columns`` of it, the rows ``filters`` keeps),
    checked first: `stage_file`, then the file's columns: each named once, every field of ``schema`` with
    its type (the table the stage writes), or without one, the columns read and filtered on; then every
    floating-point value read (coordinates, times; lists of them) finite. A missing, foreign, truncated or
    damaged file, one of another schema, or a NaN or infinity is a `stage_file_error`."""
    stage_file(path, PARQUET)
    read = [*(columns or []), *(column for column, _, _ in filters or [])]
    try:
        if problem := _schema_problem(pq.read_schema(path), schema, read):
            raise stage_file_error(path, problem)
        table = pq.read_table(path, columns=_listed(columns), filters=_listed(filters))
        if (bad := _not_finite(table)) is not None and filters:  # named by its row in the file, not among the rows kept
            bad = _not_finite(pq.read_table(path, columns=[bad[0]]))
    except (pa.ArrowException, OSError) as exc:  # a damaged footer or page
        raise stage_file_error(path, f"damaged Parquet file ({exc})") from None
    if bad is not None:
        raise stage_file_error(path, f"{bad[0]} is {bad[2]} in row {bad[1] + 1} (NaN/inf not allowed)")
    if problem := _offsets_problem(table):
        raise stage_file_error(path, problem)
    return table


def _offsets_problem(table: pa.Table) -> str | None:
    """Where ``table`` is an index of ``.npy`` shards (columns ``shard`` and ``offset``: the fields' and the
    environment pieces' indexes), a shard whose offsets are not 0 .. n - 1, each once, as label and patches
    write them (the readers index a shard's arrays by them: an offset past the end was an IndexError, a
    negative one silently read a row from the end); None otherwise."""
    if not {"shard", "offset"} <= set(table.column_names) or table.num_rows == 0:
        return None
    counts = table.group_by("shard").aggregate([("offset", "count"), ("offset", "count_distinct"), ("offset", "min"), ("offset", "max")])
    for entry in counts.to_pylist():
        n = entry["offset_count"]
        if entry["offset_count_distinct"] != n or entry["offset_min"] != 0 or entry["offset_max"] != n - 1:
            return (f"shard {entry['shard']!r} has offsets {entry['offset_min']} to {entry['offset_max']} for its {n} rows "
                    f"({entry['offset_count_distinct']} distinct), want each of 0 to {n - 1} once (the rows of its arrays)")  # fmt: skip
    return None


def _not_finite(table: pa.Table) -> tuple[str, int, float] | None:
    """The first floating-point column of ``table`` (or fixed-size list of floats) holding a NaN or an
    infinity: its name, the first such row (0-based) and the value; None if every value is finite."""
    for name, column in zip(table.column_names, table.columns):
        listed = isinstance(column.type, pa.FixedSizeListType)
        values, width = (pc.list_flatten(column), column.type.list_size) if listed else (column, 1)
        if not pa.types.is_floating(values.type):
            continue
        first = pc.index(pc.invert(pc.is_finite(values)), True).as_py()
        if first >= 0:
            return name, first // width, values[first].as_py()
    return None


def read_stage_json(path: str | os.PathLike[str], missing: str = "is missing") -> dict[str, Any]:
    """The JSON mapping another stage wrote at ``path`` (a split file, say): `stage_file`, then UTF-8 text
    holding one JSON object nested at most `MAX_JSON_DEPTH` deep; anything else is a `stage_file_error`
    (with the line of a syntax error)."""
    path = stage_file(path, JSON, missing)
    too_deep = f"nested deeper than {MAX_JSON_DEPTH} levels (potential_field.paths.MAX_JSON_DEPTH)"
    try:
        value = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise stage_file_error(path, "not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise stage_file_error(path, f"not valid JSON ({exc.msg})", exc.lineno) from None
    except RecursionError:  # deeper than Python's parser goes
        raise stage_file_error(path, too_deep) from None
    if not isinstance(value, dict):
        raise stage_file_error(path, f"not {JSON.name} (found {json.dumps(value)[:40]})")
    if _depth_beyond(value, MAX_JSON_DEPTH):
        raise stage_file_error(path, too_deep)
    return value


def _depth_beyond(value: dict[str, Any] | list[Any], limit: int) -> bool:
    """Whether ``value``'s containers nest more than ``limit`` deep (``value`` itself the first level)."""
    level: list[Any] = [value]
    for _ in range(limit):
        inside = (inner for outer in level for inner in (outer.values() if isinstance(outer, dict) else outer))
        level = [inner for inner in inside if isinstance(inner, dict | list)]
        if not level:
            return False
    return True


def read_split_file(path: str | os.PathLike[str], missing: str = "is missing") -> dict[str, dict[str, list[str]]]:
    """The split file ingest wrote at ``path`` (`read_stage_json`): fold -> ``SPLITS`` (train and test, and
    optionally val) -> source file names. Any other structure is a `stage_file_error` naming the fold and
    split, before a reader indexes into it."""
    splits = read_stage_json(path, missing)
    for fold, lists in splits.items():
        if not isinstance(lists, dict):
            raise stage_file_error(path, f"fold {fold!r} is {json.dumps(lists)[:40]}, not a mapping of its splits to file names: a damaged split file")
        extra = [name for name in lists if name not in SPLITS]
        lacking = [name for name in ("train", "test") if name not in lists]
        if extra or lacking:
            what = f"has a split {extra[0]!r}" if extra else f"has no {lacking[0]!r} split"
            raise stage_file_error(path, f"fold {fold!r} {what} (a fold has train, test and optionally val): a damaged split file")
        for name, files in lists.items():
            if not isinstance(files, list) or not all(isinstance(file, str) for file in files):
                raise stage_file_error(path, f"{fold}/{name} is {json.dumps(files)[:40]}, not a list of file names: a damaged split file")
    return splits


def _listed(values: Sequence[Any] | None) -> list[Any] | None:
    """``values`` as the list pyarrow wants (None stays None: every column, no filter)."""
    return None if values is None else list(values)


def _schema_problem(found: pa.Schema, schema: pa.Schema | None, read: Sequence[str]) -> str | None:
    """A column ``found`` names twice, what it lacks of ``schema`` (or of the ``read`` columns), or a column of
    another type; None if nothing."""
    repeated = [(name, count) for name, count in Counter(found.names).items() if count > 1]
    if repeated:
        return f"column {repeated[0][0]} appears {repeated[0][1]} times (a stage writes each column once)"
    wanted = list(schema.names) if schema is not None else list(dict.fromkeys(read))
    if missing := [name for name in wanted if name not in found.names]:
        return f"lacks the column(s) {', '.join(missing)} (found: {', '.join(found.names) or 'none'})"
    for field in schema or []:
        if found.field(field.name).type != field.type:
            return f"column {field.name} has type {_type_name(found.field(field.name).type)}, want {_type_name(field.type)}"
    return None


def _type_name(kind: pa.DataType) -> str:
    """A column type as pyarrow writes it, without the item's field name (``item`` in a schema,
    ``element`` once read back from Parquet), which equal types may differ in."""
    if isinstance(kind, pa.FixedSizeListType):
        return f"fixed_size_list<{_type_name(kind.value_type)}>[{kind.list_size}]"
    return str(kind)
