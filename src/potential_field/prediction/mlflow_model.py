"""Each trained fold as one registered MLflow pyfunc model, ``models:/potential-field-<fold>/<version>``.

The model holds the fold's checkpoints (the five stage-wise networks and the fine-tuned full model,
as ``FoldNetworks.load`` reads them), a JSON config with exactly the params a prediction reads
(``prediction_config``), and for an ETH/UCY fold its held-out scene's image and homography as the
default scene. ``predict`` takes a tracks DataFrame (frame, agent_id, x, y in meters) and returns the
table ``potential-field predict`` writes, through the same checks and prediction
(``user_tracks.predict_dataframe``); bad input raises MLflow's ``MlflowException`` (INVALID_PARAMETER_VALUE)
whose message is the command's ``error:`` line, so ``mlflow models serve`` answers it with a 400::

    model = mlflow.pyfunc.load_model("models:/potential-field-eth/latest")
    table = model.predict(tracks, params={"k": 20, "seed": 0})  # agent_id, sample (-1 = mean), step, frame, x, y

Another scene: ``params={"image": ..., "homography": ...}`` per call, or
``load_model(uri, model_config={"image": ..., "homography": ...})`` for every call of that load.

``register_fold_model`` logs the model in a run of the ``models`` experiment and registers it in the
same SQLite database (``tracking.tracking_uri()``). Each version carries a SHA-256 of what it holds,
the package's source code included (a model loads with the installed package's code, not a pickle:
`package_code_hash`); when the latest version has the same, nothing is logged, so registering again
after an unchanged ``dvc repro`` adds nothing. Each version is also tagged with that code hash and, in a
git checkout, the commit it was registered from.
"""

from __future__ import annotations

import json
import numbers
import shutil
import subprocess
import tempfile
import warnings
from collections.abc import Iterable, Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import mlflow
import pandas as pd
from mlflow.exceptions import MlflowException
from mlflow.models import ModelSignature
from mlflow.protos.databricks_pb2 import INVALID_PARAMETER_VALUE
from mlflow.types import ColSpec, ParamSchema, ParamSpec, Schema
from pydantic import BaseModel, ValidationError, create_model

from potential_field.code_hash import PACKAGE_DIR, content_hash, package_code_hash
from potential_field.config import describe_error
from potential_field.errors import InputError
from potential_field.params_schema import DataBase, Eval, Fields, Model, Patches, Predict, Sampler, Section, Windows
from potential_field.paths import read_stage_json
from potential_field.prediction.exported import GRAPH_FILE, RUNTIMES, ExportedPath, cached_graph, network_files
from potential_field.prediction.user_tracks import Scene, fold_networks, predict_dataframe
from potential_field.tracking import run_tags, tracking_uri, use_experiment

EXPERIMENT = "models"
HASH_TAG = "content_sha256"  # on each model version: the checkpoints, config, default scene and code it holds
CODE_TAG = "code_sha256"  # the package's source files (`package_code_hash`), always
COMMIT_TAG = "git_commit"  # the checkout's HEAD, where the package runs from one
NETWORKS_ARTIFACT, CONFIG_ARTIFACT, IMAGE_ARTIFACT, HOMOGRAPHY_ARTIFACT = "networks", "config", "image", "homography"
GRAPH_ARTIFACT = "graph"  # the exported predict path of the config's sampler and K (prediction.exported), run by onnxruntime
# The model as code (MLflow's models from code): loading imports FoldModel from the installed package
# instead of unpickling an object, so a model loads with the package's code of the day.
MODEL_CODE = "from mlflow.models import set_model\n\nfrom potential_field.prediction.mlflow_model import FoldModel\n\nset_model(FoldModel())\n"


def model_name(fold: str) -> str:
    """The registered model of a fold."""
    return f"potential-field-{fold}"


def prediction_config(params: Mapping[str, Any], dataset: str) -> dict[str, Any]:
    """The part of ``params.yaml`` a prediction on ``dataset``'s networks reads (``user_tracks``'s ``config``)."""
    data = params["data"][dataset]
    return {
        "model": params["model"],
        "fields": {dataset: params["fields"][dataset]},
        "windows": {dataset: params["windows"][dataset]},
        "data": {dataset: {key: data[key] for key in ("limits", "scene_checks", "frames_per_step", "seconds_per_step")}},
        "patches": {dataset: {"border_value": params["patches"][dataset]["border_value"]}},
        "eval": {key: params["eval"][key] for key in ("k_samples", "batch_size")},
        "predict": params["predict"],
        "sampler": params["sampler"],
    }


def check_prediction_config(config: Mapping[str, Any], dataset: str) -> None:
    """Refuse a model's config that lacks a section ``prediction_config`` writes today: a version registered
    by an older package (before ``patches`` was added, say) would otherwise fail with a bare KeyError."""
    sections = {"model": (), "fields": (dataset,), "windows": (dataset,), "data": (dataset,), "patches": (dataset, "border_value"),
                "eval": ("batch_size",), "predict": (), "sampler": ()}  # fmt: skip
    for section, path in sections.items():
        node: Any = config
        for key in (section, *path):
            if not isinstance(node, Mapping) or key not in node:
                where = ".".join((section, *path))
                raise InputError(f"{CONFIG_ARTIFACT} artifact", f"has no '{where}': the model was registered by an older potential-field; "
                                 "register it again with `potential-field register`")  # fmt: skip
            node = node[key]


def config_schema(dataset: str) -> type[BaseModel]:
    """The schema of ``prediction_config``'s output: params.yaml's own section models (`params_schema`), and
    for the sections it copies in part (``data``, ``patches``, ``eval``) the fields it copies, with their rules."""

    def part(name: str, section: type[BaseModel], keys: tuple[str, ...]) -> type[BaseModel]:
        return create_model(name, __base__=Section, **{key: (section.model_fields[key].annotation, section.model_fields[key]) for key in keys})

    def of_dataset(name: str, section: type[BaseModel]) -> type[BaseModel]:
        return create_model(name, __base__=Section, **{dataset: (section, ...)})

    data = part("DataPart", DataBase, ("limits", "scene_checks", "frames_per_step", "seconds_per_step"))
    return create_model(
        "PredictionConfig", __base__=Section, model=(Model, ...), fields=(of_dataset("FieldsOf", Fields), ...),
        windows=(of_dataset("WindowsOf", Windows), ...), data=(of_dataset("DataOf", data), ...),
        patches=(of_dataset("PatchesOf", part("PatchesPart", Patches, ("border_value",))), ...),
        eval=(part("EvalPart", Eval, ("k_samples", "batch_size")), ...), predict=(Predict, ...), sampler=(Sampler, ...),
    )  # fmt: skip


def read_model_config(path: Path) -> tuple[dict[str, Any], str]:
    """A registered model's config artifact and the one dataset its networks were trained on: `read_stage_json`
    (a readable file of UTF-8 JSON, one object, bounded nesting), a ``data`` mapping of exactly one dataset, and
    every section `prediction_config` writes (`check_prediction_config`). A damaged file was a JSONDecodeError,
    UnicodeDecodeError, RecursionError, TypeError or ValueError traceback at the model's load."""
    again = "register the fold again with `potential-field register`"
    try:
        config = read_stage_json(path, "is missing")
    except InputError as exc:
        raise InputError(path, f"{exc.reason}: a damaged {CONFIG_ARTIFACT} artifact of a registered model; {again}", exc.line) from None
    data = config.get("data")
    if not isinstance(data, dict) or len(data) != 1:
        found = f"{len(data)} datasets ({', '.join(map(str, data))})" if isinstance(data, dict) else json.dumps(data)[:40]
        raise InputError(f"{CONFIG_ARTIFACT} artifact", f"'data' holds {found}, want the one dataset the networks were trained on: a damaged model; {again}")
    (dataset,) = data
    check_prediction_config(config, dataset)
    try:
        config_schema(dataset).model_validate(config)
    except ValidationError as exc:  # a hand-edited value (register writes it from a checked params.yaml)
        errors = exc.errors(include_url=False)
        raise InputError(f"{CONFIG_ARTIFACT} artifact", f"{describe_error(errors[0])}: a damaged model; {again}") from None
    return config, dataset


def default_scene(params: Mapping[str, Any], fold: str, dataset: str) -> tuple[Path, Path] | None:
    """(image, homography) of the scene an ETH/UCY fold holds out; None for SDD, whose scenes have no homography."""
    if dataset != "eth_ucy":
        return None
    data = params["data"][dataset]
    root = Path(data["root"]) / fold
    return root / data["image"], root / data["homography"]


def signature(config: Mapping[str, Any]) -> ModelSignature:
    """Tracks in, the prediction table out; K, the seed and another scene as params."""
    inputs = Schema([ColSpec("long", "frame"), ColSpec("long", "agent_id"), ColSpec("double", "x"), ColSpec("double", "y")])
    outputs = Schema([ColSpec("long", "agent_id"), ColSpec("integer", "sample"), ColSpec("integer", "step"), ColSpec("long", "frame"),
                      ColSpec("double", "x"), ColSpec("double", "y")])  # fmt: skip
    params = ParamSchema([ParamSpec("k", "long", int(config["eval"]["k_samples"])), ParamSpec("seed", "long", 0),
                          ParamSpec("image", "string", ""), ParamSpec("homography", "string", "")])  # fmt: skip
    return ModelSignature(inputs, outputs, params)


def requirements() -> list[str]:
    """This package and its pinned dependencies, as installed: given, so MLflow infers nothing (slow)."""
    package = "potential-field"
    pins = [r for r in metadata.requires(package) or [] if ";" not in r]  # the extras (dev) left out
    return [f"{package}=={metadata.version(package)}", *pins]


def _scene(given: Mapping[str, Any] | None, where: str, config: Mapping[str, Any], dataset: str) -> Scene | None:
    """The scene of ``given["image"]`` and ``given["homography"]`` (both or neither; "" is none)."""
    image, homography = (given or {}).get("image") or "", (given or {}).get("homography") or ""
    if not (image or homography):
        return None
    if not (image and homography):
        raise InputError(f"{where}.image/{where}.homography", "give both the scene image and its homography")
    return Scene.read(Path(image), Path(homography), config["data"][dataset], dataset)


def _graph(model_config: Mapping[str, Any] | None, artifacts: Mapping[str, str]) -> ExportedPath | None:
    """The exported graph of the model's ``graph`` artifact in an onnxruntime session, unless
    ``model_config["runtime"]`` is ``torch`` (or the model, registered before it had one, holds none)."""
    runtime = (model_config or {}).get("runtime") or "onnxruntime"
    if runtime not in RUNTIMES:
        raise InputError("model_config.runtime", f"unknown runtime {runtime!r} (known: {', '.join(RUNTIMES)})")
    if runtime == "torch" or GRAPH_ARTIFACT not in artifacts:
        return None
    return ExportedPath(Path(artifacts[GRAPH_ARTIFACT]) / GRAPH_FILE, where="model_config.runtime")


def _integer(params: Mapping[str, Any], key: str, default: int | None) -> int | None:
    """``params[key]`` as an int (``default`` where absent or None): text, a fraction or a boolean is refused,
    where ``int()`` raised a ValueError or truncated (``k=1.5`` drew 1 sample, ``k=True`` 1)."""
    value = params.get(key)
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"params.{key}", f"must be an integer, found {value!r}")
    return int(value)


class FoldModel(mlflow.pyfunc.PythonModel):
    """A fold's trained networks as a pyfunc: tracks DataFrame in, ``potential-field predict``'s table out."""

    graph: ExportedPath | None = None  # the exported graph of the model's artifact (``load_context``), None: torch for every call

    def load_context(self, context: mlflow.pyfunc.PythonModelContext) -> None:
        """The networks and config from the artifacts; the scene of ``model_config``, else the default one."""
        artifacts = context.artifacts
        self.config, self.dataset = read_model_config(Path(artifacts[CONFIG_ARTIFACT]))
        try:
            self.networks = fold_networks(Path(artifacts[NETWORKS_ARTIFACT]), self.config, self.dataset)
        except InputError as exc:  # a damaged or foreign checkpoint of the artifact: it came from `register`
            raise InputError(exc.source, f"{exc.reason} (a checkpoint of this registered model, copied from the fold's models/ "
                             "by `potential-field register`: register the fold again)") from None  # fmt: skip
        self.graph = _graph(context.model_config, artifacts)
        default = {"image": artifacts.get(IMAGE_ARTIFACT), "homography": artifacts.get(HOMOGRAPHY_ARTIFACT)}
        self.scene = _scene(context.model_config, "model_config", self.config, self.dataset) or _scene(default, "artifacts", self.config, self.dataset)

    def predict(self, context: mlflow.pyfunc.PythonModelContext, model_input: pd.DataFrame, params: dict[str, Any] | None = None) -> pd.DataFrame:
        """The mean and K sampled futures of every fully observed agent: agent_id, sample (-1 = mean),
        step, frame, x, y. ``params``: k, seed, and image with homography for another scene."""
        params = params or {}
        try:
            scene = _scene(params, "params", self.config, self.dataset) or self.scene
            if scene is None:
                raise InputError("params.image/params.homography", "this model has no default scene: give the scene image and its homography")
            table = predict_dataframe(model_input, scene, self.networks, self.config, self.dataset, _integer(params, "k", None),
                                      _integer(params, "seed", 0), self.config["sampler"], graph=self.graph)  # fmt: skip
        except InputError as exc:  # MLflow's own kind of bad input: a 400 with this line from `mlflow models serve`
            raise MlflowException(f"error: {exc}", error_code=INVALID_PARAMETER_VALUE) from None
        return table.to_pandas()


def source_commit(package_dir: Path = PACKAGE_DIR) -> str | None:
    """The commit (HEAD) of the git checkout holding ``package_dir``; None when there is none (an
    installed wheel) or git is missing. The code hash, not the commit, says whether the files were edited."""
    try:
        done = subprocess.run(["git", "rev-parse", "HEAD"], cwd=package_dir, capture_output=True, text=True, timeout=30, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def latest_version(client: mlflow.MlflowClient, name: str) -> Any | None:
    """The registered model's highest version (a ``ModelVersion``), None before the first."""
    versions = client.search_model_versions(f"name = '{name}'")
    return max(versions, key=lambda v: int(v.version), default=None)


def register_fold_model(fold: str, benchmark: str, dataset: str, params: Mapping[str, Any], models_dir: Path) -> str:
    """Log the fold's networks (``models_dir/<benchmark>/<fold>``) as a pyfunc model and register it as
    ``potential-field-<fold>``; returns the version. The latest version holding the same content is
    returned as it is, without logging again. A new version's networks are loaded first, with every
    check a prediction makes (``fold_networks``): a fold that could not predict is not registered."""
    fold_dir = models_dir / benchmark / fold
    networks = network_files(fold_dir)
    scene = default_scene(params, fold, dataset)
    for path in [*networks.values(), *(scene or ())]:
        if not path.is_file():
            raise InputError(path, "missing: train the fold (dvc repro) or restore the scene's files")
    config = prediction_config(params, dataset)
    files = {f"{NETWORKS_ARTIFACT}/{name}": path for name, path in networks.items()}
    if scene:
        files |= {f"{IMAGE_ARTIFACT}/{scene[0].name}": scene[0], f"{HOMOGRAPHY_ARTIFACT}/{scene[1].name}": scene[1]}
    code_hash = package_code_hash()
    digest = content_hash(files, config, code_hash)
    client = mlflow.MlflowClient(tracking_uri())
    latest = latest_version(client, model_name(fold))
    if latest is not None and latest.tags.get(HASH_TAG) == digest:
        return str(latest.version)
    checked = fold_networks(fold_dir, config, dataset, owner=(benchmark, fold))  # a damaged or foreign checkpoint: refused here, not at load
    with tempfile.TemporaryDirectory() as staging:
        graph = Path(staging) / GRAPH_ARTIFACT / GRAPH_FILE  # the predict path of the config's sampler and default K, exported once
        graph.parent.mkdir()
        shutil.copyfile(cached_graph(lambda: checked, fold_dir, (benchmark, fold), config, dataset, config["sampler"], int(config["eval"]["k_samples"])), graph)
        folder = Path(staging) / NETWORKS_ARTIFACT  # the fold's layout, as FoldNetworks.load reads it
        for name, path in networks.items():
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, folder / name)
        (Path(staging) / "config.json").write_text(json.dumps(config, indent=2, sort_keys=True))
        (Path(staging) / "fold_model.py").write_text(MODEL_CODE)
        artifacts = {NETWORKS_ARTIFACT: str(folder), CONFIG_ARTIFACT: str(Path(staging) / "config.json"), GRAPH_ARTIFACT: str(graph.parent)}
        if scene:
            artifacts |= {IMAGE_ARTIFACT: str(scene[0]), HOMOGRAPHY_ARTIFACT: str(scene[1])}
        use_experiment(EXPERIMENT)
        commit = source_commit()
        tags = {"benchmark": benchmark, "fold": fold, "dataset": dataset, HASH_TAG: digest, CODE_TAG: code_hash}
        tags |= {COMMIT_TAG: commit} if commit else {}
        with mlflow.start_run(run_name=f"{benchmark}/{fold}", tags=run_tags(**tags)), warnings.catch_warnings():
            # no input example: MLflow would run the model on it while logging, and the signature says it all
            warnings.filterwarnings("ignore", message=".*An input example was not provided", category=UserWarning)
            info = mlflow.pyfunc.log_model(name="model", python_model=str(Path(staging) / "fold_model.py"), artifacts=artifacts,
                                           signature=signature(config), pip_requirements=requirements(),
                                           model_config={"image": "", "homography": "", "runtime": "onnxruntime"})  # the keys a load may set  # fmt: skip
        version = mlflow.register_model(info.model_uri, model_name(fold), tags=tags)
    return str(version.version)


def register_folds(params: Mapping[str, Any], models_dir: Path, folds: Sequence[str] | None = None) -> dict[str, str]:
    """Register each fold of ``folds`` (default: every key of ``params["evaluations"]``) whose networks
    exist, printing its ``models:/`` URI or why it was skipped; returns fold -> version."""
    versions = {}
    for fold in _known(params, folds):
        spec = params["evaluations"][fold]
        missing = [path for path in network_files(models_dir / spec["benchmark"] / fold).values() if not path.is_file()]
        if missing:
            print(f"register: skipped fold {fold}: {missing[0]} is missing (train it first)")
            continue
        versions[fold] = register_fold_model(fold, spec["benchmark"], spec["dataset"], params, models_dir)
        print(f"register: models:/{model_name(fold)}/{versions[fold]}")
    return versions


def _known(params: Mapping[str, Any], folds: Iterable[str] | None) -> list[str]:
    """``folds`` (all evaluations where None), each a key of ``params["evaluations"]``."""
    chosen = list(params["evaluations"] if folds is None else folds)
    for fold in chosen:
        if fold not in params["evaluations"]:
            raise InputError("--fold", f"unknown fold {fold!r} (known: {', '.join(params['evaluations'])})")
    return chosen
