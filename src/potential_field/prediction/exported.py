"""The predict path as one exported graph, run by ONNX Runtime (``predict --runtime onnxruntime``).

What is exported: a fold's networks (batch norms folded, as ``FoldNetworks`` runs them), the fields'
fusion, the single rollout and the sampler's K rollouts; from a batch's network inputs
(``BATCH_INPUTS``) and the sampler's noise to the agents' futures (N, 1 + K, T, 2) in agent-frame
cells, the mean first. It is one ONNX graph (``torch.onnx.export``, the torch.export-based exporter,
opset ``OPSET``), run by ONNX Runtime's CPU provider with all its graph optimisations and torch's
thread count. The noise is an input of the graph, drawn outside it exactly as the torch path draws
it (``samplers.draw_noise``), so one seed gives the same samples on both. The number of agents is
dynamic; the sampler and K are fixed in the graph (its metadata names them). fp32 only: the torch
path stays the reference that evaluation uses; the graph equals it within float rounding
(``tests/test_exported.py``, ``benchmarks/bench_predict_split.py --parity``).

Exporting takes about half a minute, so a graph is kept: in a registered MLflow model as its
``graph`` artifact, copied there by ``register`` from the cache folder that ``potential-field predict``
uses too (``$POTENTIAL_FIELD_CACHE``, default ``~/.cache/potential-field``), named by a SHA-256 of
everything the graph is built from (``graph_key``): the checkpoints' bytes, the fold they must belong
to, the config the prediction reads, the sampler and K, the package's code, and the versions of torch,
the exporter and the runtime. Each graph records its key, so one copied under another's name is refused.
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import os
import warnings
from collections.abc import Iterator, Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from potential_field.code_hash import content_hash, package_code_hash
from potential_field.data.atomic import atomic_paths
from potential_field.errors import InputError
from potential_field.fields.observed import column_names
from potential_field.geometry.frames import geometry_of
from potential_field.models.build import NETWORKS, Owner
from potential_field.prediction.predictor import FULL, FoldNetworks, finetuned_path
from potential_field.prediction.rollout import rollout
from potential_field.prediction.samplers import SamplerNoise, draw_noise, draw_samples

RUNTIMES = ("torch", "onnxruntime")
RUNTIME_PACKAGES = ("torch", "onnx", "onnxscript", "onnxruntime")  # what a graph is exported and run with
BATCH_INPUTS = ("image", "past_cells", "neighbour_field", "neighbour_visited", "neighbour_states", "neighbour_present", "observed_features")
NOISE_INPUTS = ("heading", "speed", "uniform", "points")  # SamplerNoise's fields, those the sampler draws
OPSET = 18
GRAPH_FILE = "graph.onnx"
KEY_PROP = "graph_key"  # the metadata entry holding the `graph_key` a graph was exported under (its cache file's name)
FINETUNED = "full"  # the fine-tuned variant the graph and the registered model predict with, as `potential-field predict` does


class PathGraph(nn.Module):
    """The fold's networks, fused fields, single rollout and K sampled rollouts as one module: the
    network inputs of ``BATCH_INPUTS`` and the sampler's draws (``SamplerNoise``'s fields) in, the futures
    (N, 1 + K, T, 2) cells out (the full model's fields: environment and social force on)."""

    def __init__(self, networks: FoldNetworks, sampler: Mapping[str, Any], k: int) -> None:
        super().__init__()
        self.nets = nn.ModuleDict(networks.nets)  # registered here, so the export holds their weights
        self.networks, self.sampler, self.k = networks, dict(sampler), k

    def forward(
        self, image: torch.Tensor, past_cells: torch.Tensor, neighbour_field: torch.Tensor, neighbour_visited: torch.Tensor,
        neighbour_states: torch.Tensor, neighbour_present: torch.Tensor, observed_features: torch.Tensor,
        heading: torch.Tensor, speed: torch.Tensor, uniform: torch.Tensor | None = None, points: torch.Tensor | None = None,
    ) -> torch.Tensor:  # fmt: skip
        batch = {"image": image, "past_cells": past_cells, "neighbour_field": neighbour_field, "neighbour_visited": neighbour_visited,
                 "neighbour_states": neighbour_states, "neighbour_present": neighbour_present, "observed_features": observed_features}  # fmt: skip
        fields = self.networks._fields(batch, **FULL)  # what FoldNetworks.fields runs, without its inference mode
        start = past_cells[:, -1]
        samples = draw_samples(fields, start, self.k, self.sampler, SamplerNoise(heading, speed, uniform, points)).futures
        return torch.cat([rollout(fields, start)[:, None], samples], dim=1)


def runtime_module(where: str = "--runtime") -> Any:
    """``onnxruntime``, or one ``error:`` line naming it and the fallback (``where`` = torch) when it is
    missing or fails to load."""
    try:
        import onnxruntime
    except Exception as exc:  # noqa: BLE001 - any failure of the import: missing, or a broken shared library
        raise InputError(where, f"onnxruntime is missing or fails to load ({type(exc).__name__}: {exc}); "
                         f"install the pinned one (make install) or use {where} torch") from None  # fmt: skip
    return onnxruntime


def example_inputs(config: Mapping[str, Any], dataset: str, sampler: Mapping[str, Any], k: int, n: int = 2) -> tuple[dict[str, torch.Tensor], SamplerNoise]:
    """A batch of ``n`` agents shaped and typed as ``user_tracks.predict_tracks`` builds it, and the
    sampler's draws for them: the export's example (its values only need to be finite)."""
    windows, geometry = config["windows"][dataset], geometry_of(config["fields"][dataset])
    obs_len, (height, width) = int(windows["obs_len"]), geometry.hw
    slots = int(config["model"]["social"]["max_neighbours"])
    generator = torch.Generator().manual_seed(0)
    steps = torch.arange(obs_len, dtype=torch.float32) - (obs_len - 1)  # a straight walk ending at the agent's cell
    past = torch.stack([geometry.agent_col_row[0] + steps, torch.full_like(steps, geometry.agent_col_row[1])], dim=-1)
    batch = {
        "image": torch.rand((n, 3, height, width), generator=generator),
        "past_cells": past.expand(n, obs_len, 2).contiguous(),
        "neighbour_field": torch.rand((n, 1, height, width), generator=generator),
        "neighbour_visited": torch.ones((n, 1, height, width), dtype=torch.bool),
        "neighbour_states": torch.rand((n, slots, 4), generator=generator),
        "neighbour_present": torch.ones((n, slots), dtype=torch.bool),
        "observed_features": torch.rand((n, len(column_names(obs_len))), generator=generator),
    }
    return batch, draw_noise(sampler, n, k, int(windows["pred_len"]), generator)


def noise_names(noise: SamplerNoise) -> tuple[str, ...]:
    """The fields of ``noise`` the sampler drew (the others are None)."""
    return tuple(name for name in NOISE_INPUTS if getattr(noise, name) is not None)


def export_graph(
    networks: FoldNetworks, config: Mapping[str, Any], dataset: str, sampler: Mapping[str, Any], k: int, path: Path, key: str
) -> None:  # fmt: skip
    """Write ``networks`` (fp32) with the rollout and ``sampler``'s K samples as one ONNX graph at ``path``
    (all or nothing), its agent count dynamic, its sampler, K and ``key`` (its `graph_key`) in the metadata."""
    import onnx  # the exporter's packages: imported only to export

    if networks.precision != "fp32" or networks.compiled:
        raise ValueError("only fp32 eager networks are exported")
    batch, noise = example_inputs(config, dataset, sampler, k, n=3)
    inputs = batch | {name: getattr(noise, name) for name in noise_names(noise)}
    agents = torch.export.Dim("agents", min=1, max=int(config["predict"]["max_agents"]))
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()), quiet_logger("torch.onnx"):  # the exporter reports its steps
        warnings.simplefilter("ignore")
        program = torch.onnx.export(PathGraph(networks, sampler, k).eval(), (), kwargs=inputs, dynamo=True, opset_version=OPSET,
                                    input_names=list(inputs), output_names=["futures"], dynamic_shapes={name: {0: agents} for name in inputs})  # fmt: skip
    model = program.model_proto
    onnx.helper.set_model_props(model, {"sampler": json.dumps(dict(sampler), sort_keys=True), "k": str(k), KEY_PROP: key})
    with atomic_paths([path]) as (temporary,):
        onnx.save_model(model, temporary)


@contextlib.contextmanager
def quiet_logger(name: str) -> Iterator[None]:
    """The logger ``name`` silenced below errors for the block (the exporter logs the packages it skips)."""
    logger = logging.getLogger(name)
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


class ExportedPath:
    """An exported graph (``export_graph``) in an ONNX Runtime session: ``cells`` gives what the torch
    path's fields and rollouts give for the graph's sampler and K."""

    def __init__(self, graph: Path, threads: int | None = None, where: str = "--runtime", key: str | None = None) -> None:
        runtime = runtime_module(where)
        options = runtime.SessionOptions()
        options.graph_optimization_level = runtime.GraphOptimizationLevel.ORT_ENABLE_ALL
        options.intra_op_num_threads = threads or torch.get_num_threads()
        options.inter_op_num_threads = 1
        # Its threads sleep between runs instead of spinning: spinning took the cores from the torch and
        # numpy work of the path between two runs (the noise draws took 6 times as long).
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")
        try:
            self.session = runtime.InferenceSession(str(graph), options, providers=["CPUExecutionProvider"])
        except Exception as exc:  # noqa: BLE001 - onnxruntime raises its own exception types for a damaged graph
            raise InputError(graph, f"not a readable exported graph ({type(exc).__name__}): export it again (delete it) or use {where} torch") from None
        self.graph = graph
        self.sampler, self.k = graph_metadata(graph, self.session.get_modelmeta().custom_metadata_map, where, key)
        self.inputs = [entry.name for entry in self.session.get_inputs()]

    def serves(self, sampler: Mapping[str, Any], k: int) -> bool:
        """Whether this graph draws ``sampler``'s K samples."""
        return json.loads(json.dumps(dict(sampler), sort_keys=True)) == self.sampler and k == self.k

    def feed(self, batch: Mapping[str, torch.Tensor], noise: SamplerNoise) -> dict[str, np.ndarray]:
        """The graph's inputs, by name, from a batch and its agents' draws."""
        values = {**batch, **{name: getattr(noise, name) for name in NOISE_INPUTS}}
        return {name: np.ascontiguousarray(values[name].numpy()) for name in self.inputs}

    def cells(self, batch: Mapping[str, torch.Tensor], noise: SamplerNoise) -> np.ndarray:
        """The futures (N, 1 + K, T, 2) float64 agent-frame cells of a batch and its agents' draws."""
        (futures,) = self.session.run(None, self.feed(batch, noise))
        return futures.astype(np.float64)


def graph_metadata(graph: Path, meta: Mapping[str, str], where: str, key: str | None) -> tuple[dict[str, Any], int]:
    """The sampler and K an exported graph records (``export_graph``), checked: a graph without them (another
    program's ONNX file) or, where ``key`` is given (the cache's file name), exported under another `graph_key`
    (another fold's, sampler's, K's, config's or code's graph copied into place, which predicted with the wrong
    networks) is an `InputError` naming it."""
    again = f"export it again (delete it) or use {where} torch"
    try:
        sampler, k = json.loads(meta["sampler"]), int(meta["k"])
    except (KeyError, ValueError):  # json.JSONDecodeError is a ValueError
        raise InputError(graph, f"not a graph potential-field exported (its metadata lacks a readable sampler and K): {again}") from None
    if not isinstance(sampler, dict):
        raise InputError(graph, f"not a graph potential-field exported (its sampler is {meta['sampler'][:40]}, not a mapping): {again}")
    if key is not None and not meta.get(KEY_PROP):
        raise InputError(graph, f"records no graph key (exported by an older potential-field): {again}")
    if key is not None and meta[KEY_PROP] != key:
        raise InputError(graph, f"was exported under graph key {meta[KEY_PROP][:12]}, not its name's {key[:12]}: another fold's, sampler's, "
                         f"K's, config's or code's graph copied into place; {again}")  # fmt: skip
    return sampler, k


def network_files(fold_dir: Path) -> dict[str, Path]:
    """The checkpoints a fold's full model predicts with (the five stage-wise networks and the fine-tuned
    full model), by their path inside the fold's folder, which is also their path in a registered model."""
    files = {f"{name}.ckpt": fold_dir / f"{name}.ckpt" for name in NETWORKS}
    return files | {str(finetuned_path(Path(), FINETUNED)): finetuned_path(fold_dir, FINETUNED)}


def graph_key(fold_dir: Path, owner: Owner, config: Mapping[str, Any], dataset: str, sampler: Mapping[str, Any], k: int) -> str:
    """SHA-256 of everything the fold's exported graph is built from (module docstring)."""
    read = {"windows": config["windows"][dataset], "fields": config["fields"][dataset], "max_agents": config["predict"]["max_agents"]}
    described = {"owner": list(owner), "model": config["model"], "read": read, "sampler": dict(sampler), "k": k,
                 "versions": {name: metadata.version(name) for name in RUNTIME_PACKAGES}}  # fmt: skip
    return content_hash(network_files(fold_dir), described, package_code_hash())


def cache_dir() -> Path:
    """Where ``potential-field predict`` keeps exported graphs: ``$POTENTIAL_FIELD_CACHE`` or ``~/.cache/potential-field``."""
    return Path(os.environ.get("POTENTIAL_FIELD_CACHE") or Path.home() / ".cache" / "potential-field") / "graphs"


def cached_graph(networks_of: Any, fold_dir: Path, owner: Owner, config: Mapping[str, Any], dataset: str, sampler: Mapping[str, Any], k: int) -> Path:
    """The fold's exported graph for ``sampler`` and K in the cache, exported first when the cache does
    not hold it (``networks_of()``: the fold's checked torch networks, loaded only then)."""
    key = graph_key(fold_dir, owner, config, dataset, sampler, k)
    graph = cache_dir() / f"{key}.onnx"
    if not graph.is_file():
        export_graph(networks_of(), config, dataset, sampler, k, graph, key)
    return graph


def cached_path(networks_of: Any, fold_dir: Path, owner: Owner, config: Mapping[str, Any], dataset: str, sampler: Mapping[str, Any], k: int) -> ExportedPath:
    """``cached_graph`` in an onnxruntime session (a missing runtime is named before half a minute of export)."""
    runtime_module()
    graph = cached_graph(networks_of, fold_dir, owner, config, dataset, sampler, k)
    return ExportedPath(graph, key=graph.stem)  # the graph of its name, not one copied into place
