"""The params.yaml schema: every constrained key rejects a value its constraint forbids, types are
strict, unknown keys fail, YAML and interpolation errors are one line, and docs/configuration.md is
what the schema generates.

The bad values are generated from the schema's own constraints (bounds, choices, patterns, minimum
lengths), walking the committed params.yaml, so a new constrained key is covered without a new test.
"""

from __future__ import annotations

import copy
import inspect
import math
import typing
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Literal

import annotated_types as at
import pytest
import yaml
from pydantic import BaseModel, StringConstraints
from pydantic.fields import FieldInfo

from conftest import REPO, compose_params
from pipeline import compose, ingest, windows
from potential_field import params_docs, params_schema
from potential_field.config import MAX_YAML_NODES, load_params, run_stage, validate_params
from potential_field.errors import InputError
from potential_field.params_docs import _strip, conf_defaults, description_of, descriptions, render, rows
from potential_field.params_schema import Params

COMMITTED = yaml.safe_load((REPO / "params.yaml").read_text())


def _dotted(path: tuple[Any, ...]) -> str:
    return ".".join(f"[{p}]" if isinstance(p, int) else str(p) for p in path).replace(".[", "[")


def _set(params: dict[str, Any], path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    """A copy of ``params`` with ``value`` at ``path`` (a key or list index per part)."""
    changed = copy.deepcopy(params)
    node = changed
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return changed


def _rejects(params: dict[str, Any]) -> str | None:
    """The one-line reason params are rejected for, or None when they validate."""
    try:
        validate_params(params, "params.yaml")
    except InputError as exc:
        return str(exc)
    return None


# --- walking the schema alongside the committed values --------------------------------------------


def _constraints(info_or_meta: FieldInfo | list[Any]) -> list[Any]:
    metadata = info_or_meta.metadata if isinstance(info_or_meta, FieldInfo) else info_or_meta
    flat = []
    for item in metadata:
        flat += _constraints(item) if isinstance(item, FieldInfo) else [item]
    return flat


def _bad_values(annotation: Any, metadata: list[Any], value: Any) -> Iterator[tuple[str, Any]]:
    """(constraint, a value that breaks it) for each constraint of a scalar, string or container."""
    step = 1 if isinstance(value, int) and not isinstance(value, bool) else 0.5
    for item in _constraints(metadata):
        if isinstance(item, at.Gt):
            yield f"> {item.gt}", item.gt
        elif isinstance(item, at.Ge):
            yield f">= {item.ge}", item.ge - step
        elif isinstance(item, at.Lt):
            yield f"< {item.lt}", item.lt
        elif isinstance(item, at.Le):
            yield f"<= {item.le}", item.le + step
        elif isinstance(item, at.MinLen) and item.min_length > 0:
            yield f"min length {item.min_length}", type(value)()
        elif isinstance(item, StringConstraints) and item.pattern:
            yield "pattern", "../outside"
        elif isinstance(item, StringConstraints) and item.min_length:
            yield "non-empty", ""
    if typing.get_origin(annotation) is Literal:
        choices = typing.get_args(annotation)
        yield "choices", max(choices) + 1 if all(isinstance(c, int) for c in choices) else "not-a-choice"


Case = tuple[tuple[type, str], str, tuple[Any, ...], Any]  # (owner field, constraint, path, bad value)


def constrained_cases(model: type[BaseModel], value: dict[str, Any], path: tuple[Any, ...] = ()) -> Iterator[Case]:
    """Every constraint of every field present in ``value``, with a value that breaks it."""
    for name, info in model.model_fields.items():
        if name not in value:
            continue
        annotation, metadata = _strip(info.annotation)
        yield from _field_cases((model, name), annotation, [*info.metadata, *metadata], value[name], (*path, name))


def _field_cases(owner: tuple[type, str], annotation: Any, metadata: list[Any], value: Any, path: tuple[Any, ...]) -> Iterator[Case]:
    for constraint, bad in _bad_values(annotation, metadata, value):
        yield owner, constraint, path, bad
    origin = typing.get_origin(annotation)
    if inspect.isclass(annotation) and issubclass(annotation, BaseModel):
        yield from constrained_cases(annotation, value, path)
    elif origin is list and value:
        item, item_metadata = _strip(typing.get_args(annotation)[0])
        for constraint, bad in _bad_values(item, item_metadata, value[0]):
            yield owner, f"item {constraint}", path, [bad, *value[1:]]
        if inspect.isclass(item) and issubclass(item, BaseModel):
            yield from constrained_cases(item, value[0], (*path, 0))
    elif origin is dict and value:
        key, key_metadata = _strip(typing.get_args(annotation)[0])
        first = next(iter(value))
        for constraint, bad_key in _bad_values(key, key_metadata, first):
            yield owner, f"key {constraint}", path, {**value, bad_key: value[first]}
        item, item_metadata = _strip(typing.get_args(annotation)[1])
        shapes = set()  # the first entry, and each entry with keys no earlier one has (the samplers' own keys)
        for name, entry in value.items():
            shape = tuple(sorted(entry)) if isinstance(entry, dict) else None
            if name == first or shape not in shapes:
                shapes.add(shape)
                yield from _field_cases(owner, item, item_metadata, entry, (*path, name))


def schema_constraints(model: type[BaseModel] = Params, seen: set[type] | None = None) -> set[tuple[type, str]]:
    """Every (model, field) of the schema that carries a constraint or a set of choices."""
    seen = set() if seen is None else seen
    if model in seen:
        return set()
    seen.add(model)
    found = set()
    for name, info in model.model_fields.items():
        annotation, metadata = _strip(info.annotation)
        nested = [annotation, *typing.get_args(annotation)]
        if any(True for _ in _bad_values(annotation, [*info.metadata, *metadata], 0)) or any(
            any(True for _ in _bad_values(*_strip(arg), 0)) for arg in typing.get_args(annotation) if typing.get_origin(annotation) in (list, dict)
        ):
            found.add((model, name))
        for candidate in nested:
            candidate = _strip(candidate)[0]
            if inspect.isclass(candidate) and issubclass(candidate, BaseModel):
                found |= schema_constraints(candidate, seen)
    return found


def test_committed_params_and_every_group_option_validate(tmp_path: Path) -> None:
    """params.yaml as committed, and conf/ composed with each option of each group (the smoke profile,
    the DDP and GPU trainers, ...; a dataset of data/ beside the built-in ones): unknown keys are rejected,
    yet every shipped option composes."""
    validate_params(COMMITTED, "params.yaml")
    groups = [next(iter(entry)) for entry in yaml.safe_load((REPO / "conf" / "config.yaml").read_text())["defaults"] if isinstance(entry, dict)]
    option = lambda group, stem: f"data=[default,{stem}]" if group == "data" and stem != "default" else f"{group}={stem}"  # noqa: E731
    options = [option(group, path.stem) for group in groups for path in sorted((REPO / "conf" / group).glob("*.yaml"))]
    assert "profile=smoke" in options and "trainer=ddp" in options and "data=[default,zara_generic]" in options
    for option in options:
        assert _rejects(compose_params([option])) is None, option


def test_the_large_profile_composes_to_the_gpu_run_it_is_for(tmp_path: Path) -> None:
    """`dvc exp run -S profile=large`: a params.yaml the schema accepts, with the 64 x 64 grid of 0.375 m cells
    (the same patch, the agent at the same place in meters) on every dataset, the GPU trainer from the
    profile's defaults list (a `trainer=` override still wins), and every sample in each epoch."""
    out = tmp_path / "params.yaml"
    compose.compose(["profile=large"], out)
    large, default = load_params(out), compose_params()
    assert large["profile_name"] == "large"
    for dataset in ("eth_ucy", "sdd_trajnet", "sdd_raw"):
        grid, base = large["fields"][dataset]["geometry"], default["fields"][dataset]["geometry"]
        assert (grid["height_cells"], grid["width_cells"], grid["metres_per_cell"]) == (64, 64, 0.375)
        for key, side in (("height_cells", "agent_row"), ("width_cells", "agent_col")):
            assert grid[key] * grid["metres_per_cell"] == base[key] * base["metres_per_cell"] == 24.0
            assert grid[side] * grid["metres_per_cell"] == base[side] * base["metres_per_cell"]
        assert grid["heading"] == base["heading"]
    assert large["trainer"] == yaml.safe_load((REPO / "conf/trainer/gpu.yaml").read_text())
    assert large["evaluations"] == default["evaluations"]
    for net, budget in large["train"]["budget"].items():
        assert budget["max_epochs"] >= 2 * default["train"]["budget"][net]["max_epochs"], net
        assert budget["train_samples_per_epoch"] >= 10**9, net
    compose.compose(["profile=large", "trainer=ddp"], out)
    assert load_params(out)["trainer"]["strategy"] == "ddp"


def test_every_constrained_key_rejects_a_value_its_constraint_forbids() -> None:
    from potential_field.fields.observed import OBSERVED_FAMILIES

    base = _set(COMMITTED, ("model", "speed", "features"), list(OBSERVED_FAMILIES))  # the default [] has no item to break
    for path, value in [(("model", "env", "input_norm"), "none"), (("model", "motion", "zeta", "heading"), "vector"),
                        (("train", "common", "direction_min_step_m"), 0.0), (("train", "common", "time_scales"), [0.6]),
                        (("train", "common", "lr_schedule"), "cosine"), (("train", "common", "ema_decay"), 0.98),
                        (("train", "common", "val_epoch_samples"), 1000), (("train", "common", "final_candidates"), 2),
                        (("train", "common", "env_dropout"), 0.25), (("train", "env", "piece_target"), "relative"),
                        (("model", "speed", "smoothed_speed_steps"), [2, 4]), (("model", "motion", "unit_directions"), True),
                        (("model", "modes", "count"), 4), (("samplers", "modes"), {"name": "modes", "social_force": True, "spread": 0.0})]:  # fmt: skip
        base = _set(base, path, value)  # optional, so absent from params.yaml
    cases = list(constrained_cases(Params, base))
    failures = []
    for _, constraint, path, bad in cases:
        message = _rejects(_set(base, path, bad))
        where = _dotted(path)
        if message is None or not message.startswith(f"params.yaml: {where}"):
            failures.append(f"{where} = {bad!r} ({constraint}): {message}")
    assert not failures, "\n".join(failures)
    missed = {f"{model.__name__}.{name}" for model, name in schema_constraints() - {owner for owner, *_ in cases}}
    assert not missed, f"constrained fields with no value in params.yaml to test them on: {sorted(missed)}"
    assert len(cases) > 150


@pytest.mark.parametrize(
    ("path", "value", "reason"),
    [
        (("data", "eth_ucy", "frames_per_step"), 0, "must be greater than or equal to 1, found 0"),
        (("windows", "eth_ucy", "stride"), 0, "must be greater than or equal to 1, found 0"),
        (("data", "sdd_raw", "split", "test_fraction"), 1.5, "must be less than 1, found 1.5"),
        (("data", "eth_ucy", "folds"), [], "must have at least 1 item, found []"),
        (("windows", "eth_ucy", "pred_len"), 51, "must be less than or equal to 50, found 51"),
        (("data", "sdd_raw", "frames_per_step"), 101, "must be less than or equal to 100, found 101"),
    ],
    ids=["frames_per_step_0", "stride_0", "test_fraction_1.5", "folds_empty", "pred_len_51", "frames_per_step_101"],
)
def test_the_reported_values_stop_the_stage_before_any_work(tmp_path: Path, monkeypatch, capsys, path, value, reason) -> None:
    """The issue's cases, through the stage entry points: one line, exit code 2, nothing written."""
    monkeypatch.chdir(tmp_path)
    Path("params.yaml").write_text(yaml.safe_dump(_set(COMMITTED, path, value), sort_keys=False))
    stage = windows if path[0] == "windows" else ingest
    with pytest.raises(SystemExit) as exit_info:
        run_stage(stage.main, ["--dataset", path[1]])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"error: params.yaml: {_dotted(path)}: {reason}"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["params.yaml"], "nothing but params.yaml (no split file, no output)"


def test_every_key_has_a_type() -> None:
    """A value of the wrong kind is rejected at every key the committed file has."""
    failures = []

    def leaves(node: Any, path: tuple[Any, ...]) -> Iterator[tuple[tuple[Any, ...], Any]]:
        if isinstance(node, dict) and node:
            yield path, node
            for key, value in node.items():
                yield from leaves(value, (*path, key))
        else:
            yield path, node

    checked = 0
    for path, value in leaves(COMMITTED, ()):
        if not path:
            continue
        wrong = "text" if isinstance(value, dict | list) else {"a": 1}
        message = _rejects(_set(COMMITTED, path, wrong))
        checked += 1
        if message is None or not message.startswith(f"params.yaml: {_dotted(path)}"):
            failures.append(f"{_dotted(path)} = {wrong!r}: {message}")
    assert not failures, "\n".join(failures)
    assert checked > 300


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("data", "eth_ucy", "frames_per_step"), "10"),
        (("data", "eth_ucy", "frames_per_step"), 10.0),
        (("data", "eth_ucy", "frames_per_step"), True),
        (("trainer", "deterministic"), 1),
        (("train", "common", "lr"), math.inf),
        (("train", "common", "lr"), math.nan),
        (("data", "eth_ucy", "root"), 5),
    ],
    ids=["string_for_int", "float_for_int", "bool_for_int", "int_for_bool", "inf", "nan", "int_for_string"],
)
def test_types_are_strict(path: tuple[str, ...], value: Any) -> None:
    message = _rejects(_set(COMMITTED, path, value))
    assert message is not None and message.startswith(f"params.yaml: {_dotted(path)}: must be"), message


def test_required_keys_are_named_when_missing() -> None:
    failures = []

    def required(model: type[BaseModel], value: dict[str, Any], path: tuple[Any, ...]) -> Iterator[tuple[Any, ...]]:
        for name, info in model.model_fields.items():
            if name in value and info.is_required():
                yield (*path, name)
            annotation = _strip(info.annotation)[0]
            if name in value and inspect.isclass(annotation) and issubclass(annotation, BaseModel):
                yield from required(annotation, value[name], (*path, name))

    paths = list(required(Params, COMMITTED, ()))
    for path in paths:
        changed = copy.deepcopy(COMMITTED)
        node = changed
        for part in path[:-1]:
            node = node[part]
        del node[path[-1]]
        message = _rejects(changed)
        if message is None or not message.startswith(f"params.yaml: {_dotted(path)}: missing key"):
            failures.append(f"{_dotted(path)}: {message}")
    assert not failures, "\n".join(failures)
    assert len(paths) > 200


def test_unknown_keys_are_rejected_in_every_closed_mapping() -> None:
    """A typo (in params.yaml, or a `+key=...` override) fails, naming the keys that exist there."""
    failures = []

    def mappings(model: type[BaseModel], value: dict[str, Any], path: tuple[Any, ...]) -> Iterator[tuple[tuple[Any, ...], type[BaseModel]]]:
        yield path, model
        for name, info in model.model_fields.items():
            annotation = _strip(info.annotation)[0]
            if name in value and inspect.isclass(annotation) and issubclass(annotation, BaseModel):
                yield from mappings(annotation, value[name], (*path, name))

    for path, model in mappings(Params, COMMITTED, ()):
        message = _rejects(_set(COMMITTED, (*path, "typo_key"), 1))
        expected = f"params.yaml: {_dotted((*path, 'typo_key'))}: unknown key (known: {', '.join(model.model_fields)})"
        if path in (("data",), ("windows",), ("fields",), ("patches",)):  # any other key there is a dataset of your own
            entry = "GenericData" if path == ("data",) else model.__pydantic_generic_metadata__["args"][0].__name__
            expected = f"params.yaml: {path[0]}.typo_key: must be a valid dictionary or instance of {entry}, found 1"
        if message != expected:
            failures.append(f"{expected} != {message}")
    assert not failures, "\n".join(failures)
    assert _rejects(_set(COMMITTED, ("eval", "k_sample"), 20)) == (
        "params.yaml: eval.k_sample: unknown key (known: methods, k_samples, cvm_s, collision_radius_m, group_collision_radius_m, subsets, coverage_horizons_s, batch_size, seed, benchmarks, datasets)"
    )


def test_a_dataset_of_your_own_needs_every_per_dataset_section() -> None:
    """A generic dataset is a key of data with its windows, fields and patches, and `datasets` lists it."""
    generic = {"format": "generic", "root": "data/raw/mine", "frames_per_step": 1, "seconds_per_step": 0.4,
               "limits": COMMITTED["data"]["eth_ucy"]["limits"], "scene_checks": COMMITTED["data"]["eth_ucy"]["scene_checks"], "regenerate_splits": False}  # fmt: skip
    mine = _set(COMMITTED, ("data", "mine"), generic)
    assert _rejects(mine) == "params.yaml: datasets: must list the keys of data (eth_ucy, sdd_trajnet, sdd_raw, mine), found ['eth_ucy', 'sdd_trajnet', 'sdd_raw']"
    mine["datasets"] = [*COMMITTED["datasets"], "mine"]
    assert _rejects(mine) == "params.yaml: windows.mine: missing key (every dataset of data needs its windows settings)"
    for key in ("windows", "fields", "patches"):
        mine[key]["mine"] = COMMITTED[key]["eth_ucy"]
    assert _rejects(mine) is None
    assert _rejects(_set(mine, ("data", "mine", "frames_per_step"), 10)) == (
        "params.yaml: data.mine.frames_per_step: a generic dataset's ingested frames count resampled steps, so it must be 1, found 10"
    )
    assert _rejects(_set(mine, ("data", "mine", "root"), "elsewhere/mine")) == (
        "params.yaml: data.mine.root: a generic dataset's folder must be under data/raw/ (the stages ingest and patches depend on data/raw), found elsewhere/mine"
    )
    assert _rejects(_set(mine, ("evaluations", "mine"), {"benchmark": "generic", "dataset": "mine"})) is None
    assert _rejects(_set(mine, ("evaluations", "other"), {"benchmark": "generic", "dataset": "mine"})) == (
        "params.yaml: evaluations.other: mine's split file has no fold 'other' (it has: mine)"
    )
    assert _rejects(_set(COMMITTED, ("evaluations", "eth", "dataset"), "nope")).startswith("params.yaml: evaluations.eth.dataset: 'nope' is not a dataset of data")


def test_a_transfer_pair_must_fit_its_networks() -> None:
    pair = COMMITTED["transfer"]["pairs"]["eth-to-paper"]
    assert _rejects(_set(COMMITTED, ("transfer", "pairs", "eth-to-paper", "test"), "nope")) == (
        "params.yaml: transfer.pairs.eth-to-paper.test: 'nope' is not a key of evaluations (eth, hotel, univ, zara1, zara2, trajnet, paper)"
    )
    assert _rejects(_set(COMMITTED, ("transfer", "pairs", "eth-to-paper", "train_dataset"), "sdd_raw")) == (
        "params.yaml: transfer.pairs.eth-to-paper.train_dataset: must be evaluations.eth.dataset (eth_ucy), found sdd_raw"
    )
    backwards = {**pair, "train": "paper", "train_benchmark": "sdd", "train_dataset": "sdd_raw", "test": "eth", "test_benchmark": "eth_ucy", "test_dataset": "eth_ucy"}
    assert _rejects(_set(COMMITTED, ("transfer", "pairs", "paper-to-eth"), backwards)) == (
        "params.yaml: transfer.pairs.paper-to-eth: the networks predict windows.sdd_raw.pred_len = 10 steps, fewer than windows.eth_ucy.pred_len = 12"
    )
    assert _rejects(_set(COMMITTED, ("fields", "sdd_raw", "geometry", "metres_per_cell"), 0.5)) == (
        "params.yaml: transfer.pairs.eth-to-paper: fields.eth_ucy.geometry and fields.sdd_raw.geometry differ (the networks read the test patches as they are)"
    )
    assert COMMITTED["fields"]["sdd_raw"]["geometry"]["world_y"] == "down" and "world_y" not in COMMITTED["fields"]["eth_ucy"]["geometry"]
    assert _rejects(COMMITTED) is None  # the world's handedness may differ: both frames put the agent's left on +v


def test_open_maps_take_any_name_but_type_their_entries() -> None:
    extra_fold = _set(COMMITTED, ("evaluations", "zara1b"), {"benchmark": "eth_ucy", "dataset": "eth_ucy"})
    assert _rejects(_set(extra_fold, ("data", "eth_ucy", "folds"), [*COMMITTED["data"]["eth_ucy"]["folds"], "zara1b"])) is None
    example = {"kind": "long", "fold": "eth", "source_file": "biwi_eth.txt", "benchmark": "eth_ucy", "dataset": "eth_ucy"}
    assert _rejects(_set(COMMITTED, ("figures", "predictions", "examples", "eth_again"), example)) is None
    assert _rejects(_set(COMMITTED, ("figures", "predictions", "examples", "eth_again"), {**example, "knd": "long"})) == (
        "params.yaml: figures.predictions.examples.eth_again.knd: unknown key (known: kind, fold, source_file, benchmark, dataset)"
    )


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("fields", "eth_ucy", "geometry", "agent_col"), 32.0, "fields.eth_ucy.geometry.agent_col: must be below width_cells (32), found 32.0"),
        (("fields", "sdd_raw", "geometry", "agent_row"), 40.0, "fields.sdd_raw.geometry.agent_row: must be below height_cells (32), found 40.0"),
        (("evaluations", "mars"), {"benchmark": "eth_ucy", "dataset": "eth_ucy"},
         "evaluations.mars: eth_ucy's split file has no fold 'mars' (it has: eth, hotel, univ, zara1, zara2)"),
        (("evaluations", "trajnet", "benchmark"), "kitti", "evaluations.trajnet.benchmark: 'kitti' is not a key of eval.benchmarks (eth_ucy, sdd, generic)"),
        (("evaluations", "paper", "dataset"), "sdd_trajnet", "evaluations.paper: sdd_trajnet's split file has no fold 'paper' (it has: trajnet)"),
        (("figures", "predictions", "examples", "eth_turn", "fold"), "mars",
         "figures.predictions.examples.eth_turn.fold: 'mars' is not a key of evaluations (eth, hotel, univ, zara1, zara2, trajnet, paper)"),
        (("figures", "predictions", "examples", "eth_turn", "dataset"), "sdd_trajnet",
         "figures.predictions.examples.eth_turn.dataset: must be evaluations.eth.dataset (eth_ucy), found sdd_trajnet"),
        (("figures", "predictions", "examples", "trajnet_long", "benchmark"), "eth_ucy",
         "figures.predictions.examples.trajnet_long.benchmark: must be evaluations.trajnet.benchmark (sdd), found eth_ucy"),
        (("figures", "social", "max_distance_m"), 4.9, "figures.social.max_distance_m: 4.9 is not a whole number of bin_m (0.25)"),
        (("figures", "social", "bin_m"), 6.0, "figures.social.max_distance_m: 5.0 is not a whole number of bin_m (6.0)"),
        (("windows", "sdd_trajnet", "pred_len"), 10, "windows.sdd_trajnet: obs_len + pred_len (18) must equal data.sdd_trajnet.segment_steps (20)"),
        (("windows", "sdd_trajnet", "stride"), 1, "windows.sdd_trajnet.stride: only the scene protocol takes it"),
        (("windows", "eth_ucy", "protocol"), "segment", "windows.eth_ucy.stride: only the scene protocol takes it"),
        (("eval", "datasets", "sdd_raw", "horizons_s"), [1.0, 4.4], "eval.datasets.sdd_raw.horizons_s: 4.4 s is outside the prediction (0.4 s to 4 s)"),
        (("eval", "datasets", "sdd_raw", "horizons_s"), [0.2], "eval.datasets.sdd_raw.horizons_s: 0.2 s is outside the prediction (0.4 s to 4 s)"),
        (("model", "env", "depth"), 5, "fields.eth_ucy.geometry: the 32 x 32 patch is not divisible by 64, which model.env needs"),
        (("model", "inertial", "n_up"), 6, "fields.eth_ucy.geometry: the 32 x 32 patch is not divisible by 64, which model.inertial needs"),
        (("fields", "sdd_raw", "geometry", "height_cells"), 24, "fields.sdd_raw.geometry: the 24 x 32 patch is not divisible by 16, which model.env needs"),
        (("data", "eth_ucy", "folds"), ["eth", "hotel", "univ", "zara1", "zara2", "eth"], "data.eth_ucy.folds: lists a fold twice"),
        (("eval", "methods"), ["linear", "linear"], "eval.methods: lists a method twice"),
        (("data", "sdd_trajnet", "splits"), ["train", "train"], "data.sdd_trajnet.splits: lists a split twice"),
        (("data", "sdd_raw", "image"), "raw/{scene}/{vid}.jpg", "data.sdd_raw.image: unknown placeholder(s) ['vid']; known: {scene}, {video}"),
        (("data", "sdd_trajnet", "image"), "raw/{scene", "data.sdd_trajnet.image: expected '}' before end of string"),
        (("eval", "k_samples"), 51, "eval.k_samples: 51 is above predict.max_k (50), the default --k of predict"),
        (("model", "speed", "features"), ["step_speeds", "walking"], "model.speed.features[1]: must be 'step_speeds', 'speed_changes', "
         "'stopped', 'neighbours', 'nearest_ahead' or 'scene_speed', found 'walking'"),
        (("model", "speed", "features"), ["stopped", "stopped"], "model.speed.features: lists a family twice"),
        (("model", "speed", "base_speed_steps"), -1, "model.speed.base_speed_steps: must be greater than or equal to 2, found -1"),
        (("model", "speed", "base_speed_steps"), 9, "model.speed.base_speed_steps: 9 is above windows.eth_ucy.obs_len (8)"),
        (("model", "social", "force_groups"), 13, "model.social.force_groups: 13 is above windows.eth_ucy.pred_len (12)"),
        (("model", "social", "inputs"), ["field", "field"], "model.social.inputs: lists a family twice"),
        (("model", "speed", "pooled_size"), 4, "model.speed.pooled_size: 4 is above the side of psi's deepest map (2 for the 32 x 32 patch"),
        (("fields", "eth_ucy", "geometry", "heading_steps"), 1, "fields.eth_ucy.geometry.heading_steps: must be greater than or equal to 2"),
        (("fields", "eth_ucy", "geometry", "heading_steps"), 3, "fields.eth_ucy.geometry.heading_steps: only the least_squares heading uses it"),
        (("train", "common", "time_scales"), [0.6, 1.0], "train.common.time_scales: factors must be distinct and none 1"),
        (("train", "common", "time_scales"), [0.6, 0.6], "train.common.time_scales: factors must be distinct and none 1"),
        (("train", "common", "time_scales"), [5.0], "train.common.time_scales[0]: must be less than or equal to 4"),
        (("robustness", "folds"), ["eth", "trajnet"], "robustness.folds: 'trajnet' is a fold of sdd on sdd_trajnet, not of robustness.benchmark"),
        (("robustness", "folds"), ["eth", "mars"], "robustness.folds: 'mars' is not a key of evaluations"),
        (("robustness", "time_scales"), [1.0, 1.0], "robustness.time_scales: an entry appears twice"),
        (("robustness", "time_scales"), [0.1], "robustness.time_scales[0]: must be greater than or equal to 0.25"),
    ],
    ids=lambda v: None,
)
def test_rules_across_keys(path: tuple[str, ...], value: Any, message: str) -> None:
    rejected = _rejects(_set(COMMITTED, path, value))
    assert rejected is not None and rejected.startswith(f"params.yaml: {message}"), rejected


def test_heading_steps_fit_the_observed_past() -> None:
    no_transfer = _set(COMMITTED, ("transfer", "pairs"), {})  # a transfer pair needs the same geometry on both sides
    least_squares = _set(no_transfer, ("fields", "sdd_raw", "geometry", "heading"), "least_squares")
    assert _rejects(_set(least_squares, ("fields", "sdd_raw", "geometry", "heading_steps"), 8)) is None  # obs_len
    assert _rejects(_set(least_squares, ("fields", "sdd_raw", "geometry", "heading_steps"), 9)) == (
        "params.yaml: fields.sdd_raw.geometry.heading_steps: 9 is above windows.sdd_raw.obs_len (8)"
    )


def test_a_scene_window_without_its_keys_is_named() -> None:
    changed = copy.deepcopy(COMMITTED)
    del changed["windows"]["sdd_raw"]["stride"]
    assert _rejects(changed) == "params.yaml: windows.sdd_raw.stride: missing key (the scene protocol needs it)"


def test_an_unused_grid_is_not_held_to_the_networks() -> None:
    """Only datasets some fold trains on must fit the networks' resolution steps."""
    only_eth = _set(COMMITTED, ("evaluations",), {"eth": {"benchmark": "eth_ucy", "dataset": "eth_ucy"}})
    only_eth["figures"]["predictions"]["examples"] = {"eth_turn": COMMITTED["figures"]["predictions"]["examples"]["eth_turn"]}
    only_eth["transfer"]["pairs"] = {}
    only_eth["seeds"]["folds"] = ["eth"]
    only_eth["robustness"]["folds"] = ["eth"]
    assert _rejects(_set(only_eth, ("fields", "sdd_raw", "geometry", "height_cells"), 24)) is None


# --- YAML and interpolation errors -----------------------------------------------------------------

LINES = (REPO / "params.yaml").read_text().splitlines(keepends=True)
FPS_LINE = next(i for i, line in enumerate(LINES) if line.strip() == "frames_per_step: 10")  # 0-based


@pytest.mark.parametrize(
    ("text", "error"),
    [
        ("".join(LINES[:FPS_LINE] + ["    bad: [1, 2\n"] + LINES[FPS_LINE:]),
         f"params.yaml:{FPS_LINE + 2}: expected ',' or ']', but got ':' (while parsing a flow sequence)"),
        ("".join(LINES[:FPS_LINE] + ["\t" + LINES[FPS_LINE].lstrip(" ")] + LINES[FPS_LINE + 1 :]),
         f"params.yaml:{FPS_LINE + 1}: a tab character where YAML needs spaces (indent with spaces only)"),
        ("".join(LINES[: FPS_LINE + 1] + LINES[FPS_LINE:]), f"params.yaml:{FPS_LINE + 2}: key 'frames_per_step' is given twice in one mapping (first on line {FPS_LINE + 1})"),
        ("".join(LINES).replace("root: data/raw/eth_ucy", "root: ${nope.key}"),
         "params.yaml: data.eth_ucy.root: Interpolation key 'nope.key' not found"),
        ("".join(LINES).replace("root: data/raw/eth_ucy", "root: ${env_var:HOME}"),
         "params.yaml: data.eth_ucy.root: Unsupported interpolation type env_var"),
        ("".join(LINES).replace("root: data/raw/eth_ucy", "root: ${nope"), "params.yaml: data.eth_ucy.root: no viable alternative at input '${nope'"),
        ("- a\n- b\n", "params.yaml: params file must be a non-empty mapping"),
        ("", "params.yaml: params file must be a non-empty mapping"),
    ],
    ids=["syntax", "tab", "duplicate_key", "unknown_interpolation", "unknown_resolver", "broken_interpolation", "a_list", "empty"],
)
def test_yaml_errors_are_one_line(tmp_path: Path, monkeypatch, capsys, text: str, error: str) -> None:
    monkeypatch.chdir(tmp_path)
    Path("params.yaml").write_text(text)
    with pytest.raises(SystemExit) as exit_info:
        run_stage(ingest.main, ["--dataset", "eth_ucy"])
    assert exit_info.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {error}"), lines


def test_a_resolvable_interpolation_is_resolved(tmp_path: Path) -> None:
    text = "".join(LINES).replace("    root: data/raw/sdd\n    split_dir", "    root: ${data.sdd_raw.root}\n    split_dir")
    (tmp_path / "params.yaml").write_text(text)
    assert load_params(tmp_path / "params.yaml")["data"]["sdd_trajnet"]["root"] == "data/raw/sdd"


def _levels(first: str, reference: str, levels: int = 9) -> str:
    """``levels`` keys, each ``reference`` formatted with the key above ten times (10^levels values resolved)."""
    return first + "".join(f"x{i}: {reference.format(*[f'x{i - 1}'] * 10)}\n" for i in range(1, levels))


BOMBS = {  # each one resolved for ever inside OmegaConf before the interpolations were counted
    "lists": _levels("x0: [1,1,1,1,1,1,1,1,1,1]\n", "[" + ",".join(["'${{{}}}'"] * 10) + "]"),
    "strings": _levels("x0: abcdefghij\n", "'" + "${{{}}}" * 10 + "'"),
    "relative_keys": _levels("x0: [1,1,1,1,1,1,1,1,1,1]\n", "[" + ",".join(["'${{..{}}}'"] * 10) + "]"),
    "through_a_reference": "y: ${x0}\n" + _levels("x0: [1,1,1,1,1,1,1,1,1,1]\n", "['${{y}}'," + ",".join(["'${{{}}}'"] * 9) + "]"),
}


@pytest.mark.usefixtures("deadline")  # a hang fails the test
@pytest.mark.parametrize("bomb", list(BOMBS.values()), ids=list(BOMBS))
def test_interpolations_that_expand_enormously_stop_at_once(tmp_path: Path, bomb: str) -> None:
    (tmp_path / "params.yaml").write_text("".join(LINES) + bomb)
    with pytest.raises(InputError) as raised:
        load_params(tmp_path / "params.yaml")
    assert str(raised.value) == (f"{tmp_path / 'params.yaml'}: has more than {MAX_YAML_NODES} nodes with its "
                                 "interpolations expanded (potential_field.config.MAX_YAML_NODES)")  # fmt: skip


def test_load_params_returns_the_values_as_written() -> None:
    """Stages get the file's own values (no conversion: the committed outputs stay byte-identical)."""
    assert load_params(REPO / "params.yaml") == COMMITTED


# --- make params ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["eval.k_samples=0"], "conf: eval.k_samples: must be greater than or equal to 1, found 0"),
        (["+eval.k_sample=3"], "conf: eval.k_sample: unknown key (known: "),
        (["windows.eth_ucy.stride=0"], "conf: windows.eth_ucy.stride: must be greater than or equal to 1, found 0"),
        (["data.eth_ucy.folds=[]"], "conf: data.eth_ucy.folds: must have at least 1 item, found []"),
        (["fields.eth_ucy.geometry.agent_col=40.0"], "conf: fields.eth_ucy.geometry.agent_col: must be below width_cells (32), found 40.0"),
        (["model.speed.base_speed_steps=-1"], "conf: model.speed.base_speed_steps: must be greater than or equal to 2, found -1"),
        (["model.speed.features=[step_speeds,gait]"], "conf: model.speed.features[1]: must be 'step_speeds', 'speed_changes', 'stopped', 'neighbours', 'nearest_ahead' or 'scene_speed', found 'gait'"),
        (["ablation.variants=[full,social_only]"], "conf: ablation.variants[1]: must be 'full', 'inertial' or 'no_social', found 'social_only'"),
        (["ablation=social_only"], "conf: In 'config': Could not find 'ablation/social_only'"),
        (["model.social.inputs=[field,speed]"], "conf: model.social.inputs[1]: must be 'field', 'mask', 'velocity', 'occupancy' or 'own_velocity', found 'speed'"),
    ],
    ids=["out_of_range", "added_unknown_key", "stride_0", "folds_empty", "agent_outside", "negative_k", "unknown_feature",
         "unknown_variant", "unknown_ablation", "unknown_social_input"],
)
def test_make_params_rejects_bad_values_and_keeps_params_yaml(tmp_path: Path, monkeypatch, capsys, overrides: list[str], message: str) -> None:
    monkeypatch.chdir(REPO)  # `make params` runs in the repository root, on its conf/
    out = tmp_path / "params.yaml"
    out.write_text("before\n")
    with pytest.raises(SystemExit) as exit_info:
        run_stage(compose.main, [*overrides, "--out", str(out)])
    assert exit_info.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {message}"), lines
    assert out.read_text() == "before\n"


# --- the schema's names follow the code's --------------------------------------------------------


def test_schema_names_match_the_code() -> None:
    from potential_field.data.ingest import DATASETS, trajnet_splits
    from potential_field.evaluation.evaluate import KNOWN_METHODS
    from potential_field.fields.observed import OBSERVED_FAMILIES, observed_columns
    from potential_field.geometry.frames import HEADINGS
    from potential_field.models.build import MODES, NETWORKS
    from potential_field.training.finetune import VARIANTS

    assert params_schema.BUILTIN_DATASETS == DATASETS
    assert set(typing.get_args(params_schema.Method)) == set(KNOWN_METHODS)
    assert typing.get_args(params_schema.Geometry.model_fields["heading"].annotation) == HEADINGS
    assert typing.get_args(params_schema.ObservedFamily) == OBSERVED_FAMILIES == tuple(observed_columns(8))
    assert tuple(params_schema.Budgets.model_fields) == (*NETWORKS, "finetune")  # the learned modes train in fine-tuning's budget
    assert tuple(params_schema.Model.model_fields) == (*NETWORKS, MODES)
    assert typing.get_args(params_schema.Variant) == tuple(VARIANTS)
    assert list(trajnet_splits(["train/a.txt"], ["train"])) == [params_schema.SDD_FOLDS["sdd_trajnet"]]


# --- docs/configuration.md ------------------------------------------------------------------------


def test_configuration_docs_are_generated_from_the_schema() -> None:
    committed = (REPO / "docs" / "configuration.md").read_text()
    assert committed == render(conf_defaults(REPO / "conf")), (
        "docs/configuration.md is stale: run `python -m potential_field.params_docs > docs/configuration.md`"
    )
    for path in ("windows.<dataset>.stride", "data.sdd_raw.split.test_fraction", "evaluations.<name>.dataset", "predict.max_k"):
        assert f"| `{path}` |" in committed


def test_every_key_has_one_description_and_none_is_stale() -> None:
    """params_descriptions.yaml describes every documented key (a sub-section has its class docstring)
    and names only fields the schema defines, each in the class that defines it."""
    texts = descriptions()
    models = {name: cls for name, cls in vars(params_schema).items() if isinstance(cls, type) and issubclass(cls, BaseModel)}
    defined = {(name, field) for name, cls in models.items() for field in cls.__dict__.get("__annotations__", {}) if field in cls.model_fields}
    described = {(name, field) for name, fields in texts.items() for field in fields}
    assert not described - defined, f"describes no field of the schema: {sorted(described - defined)}"
    undescribed = [".".join(row.path) for row in rows(texts=texts) if not row.description]
    assert not undescribed, f"no description in params_descriptions.yaml: {undescribed}"
    assert all(isinstance(text, str) and text.strip() for fields in texts.values() for text in fields.values())
    assert description_of(params_schema.SddRawData, "root", texts) == texts["DataBase"]["root"]  # from the base class


def test_a_description_is_read_from_the_file_not_the_schema(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An edited description reaches docs/configuration.md without any edit of the schema's code."""
    texts = descriptions()
    texts["Windows"]["stride"] = "EDITED stride text."
    edited = tmp_path / "params_descriptions.yaml"
    edited.write_text(yaml.safe_dump(texts))
    monkeypatch.setattr(params_docs, "DESCRIPTIONS_FILE", edited)
    assert "| EDITED stride text. |" in render(conf_defaults(REPO / "conf"))


def test_the_robustness_check_needs_a_dataset_of_the_scene_protocol() -> None:
    # A TrajNet segment is a fixed 20-step track: it cannot be read at another time scale.
    trajnet = _set(COMMITTED, ("robustness",), {**COMMITTED["robustness"], "benchmark": "sdd", "dataset": "sdd_trajnet", "folds": ["trajnet"]})
    assert _rejects(trajnet) == "params.yaml: robustness.dataset: 'sdd_trajnet' is windowed by the segment protocol; time scaling needs the scene protocol"
    paper = _set(COMMITTED, ("robustness",), {**COMMITTED["robustness"], "benchmark": "sdd", "dataset": "sdd_raw", "folds": ["paper"]})
    assert _rejects(paper) is None  # SDD raw is windowed by the scene protocol


def test_an_optional_key_takes_its_one_default_only_where_params_leave_it_out() -> None:
    from potential_field.optional_keys import DEFAULTS, optional
    from potential_field.params_schema import EnvTraining, TrainCommon

    assert optional({}, "train.common", "final_candidates") == 2
    assert optional({"final_candidates": 5}, "train.common", "final_candidates") == 5
    assert optional({"piece_target": "relative"}, "train.env", "piece_target") == "relative"
    for key, default in DEFAULTS["train.common"].items():  # the schema declares the table's values
        assert TrainCommon.model_fields[key].get_default(call_default_factory=True) == default
    assert EnvTraining.model_fields["piece_target"].default == DEFAULTS["train.env"]["piece_target"]
