"""The schema of ``params.yaml``: every key's type and range (pydantic v2); each key's meaning is in
``params_descriptions.yaml``, which no stage reads, so editing a description reruns nothing.

`potential_field.config.load_params` validates the composed configuration against `Params` at the
start of every stage and in `make params`, so a bad value stops with one line naming the key before
any work. Models are strict (``"10"`` is not a number, ``1`` not a boolean, ``10.0`` not an
integer), reject ``inf``/``nan``, and reject unknown keys: a misspelt key in ``params.yaml`` or a
``+new.key`` override is an error, not a silently ignored setting. Open maps (folds to evaluate,
figures, scene prefixes, held-out files) are ``dict[str, Model]``. A rule that ties one key to
another (the agent inside its patch, a horizon within the prediction) is a validator whose
message starts with the key it blames. ``docs/configuration.md`` is generated from this module and
the descriptions (`potential_field.params_docs`).
"""

from __future__ import annotations

import string
from typing import Annotated, Generic, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, model_validator

from potential_field.optional_keys import DEFAULTS

# The datasets with readers of their own; any other key of `data` is a generic dataset (data/generic.py).
BUILTIN_DATASETS = ("eth_ucy", "sdd_trajnet", "sdd_raw")
# Method names of `potential_field.evaluation.evaluate.KNOWN_METHODS` (a test keeps them equal).
Method = Literal["linear", "cvm", "cvm_s", "pf", "pf_stagewise", "pf_inertial", "pf_no_social", "pf_switch_inertial", "pf_switch_no_social"]
Variant = Literal["full", "inertial", "no_social"]
# Observed feature families of `potential_field.fields.observed.OBSERVED_FAMILIES` (a test keeps them equal).
# Social input families of `potential_field.models.social.SOCIAL_INPUTS` (a test keeps them equal).
SocialInput = Literal["field", "mask", "velocity", "occupancy", "own_velocity"]
ObservedFamily = Literal["step_speeds", "speed_changes", "stopped", "neighbours", "nearest_ahead", "scene_speed"]
# A name that becomes part of a DVC stage name and of output paths (metrics/<benchmark>/<fold>.json).
Name = Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9][A-Za-z0-9_-]*$")]
Text = Annotated[str, StringConstraints(min_length=1)]
# Upper bounds of the keys that decide the windows: far above every shipped value (8 + 12 steps of 10 or
# 12 frames, stride 1-2, 1-2 agents) yet low enough that a typo (pred_len: 120) stops at once. 50 steps
# of 0.4 s walk about 26 m, beyond the 24 m agent-frame patch the networks see; 100 frames a step are
# over 3 s of a 30 fps video.
MAX_WINDOW_STEPS = 50
MAX_FRAMES_PER_STEP = 100
MAX_STRIDE = 100
MAX_MIN_AGENTS = 100


class DatasetKey:
    """Marks a name that must be a key of `data` (docs/configuration.md writes it `<dataset>`)."""


DatasetName = Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9][A-Za-z0-9_-]*$"), DatasetKey()]
Seed = Annotated[int, Field(ge=0)]
TimeScale = Annotated[float, Field(ge=0.25, le=4.0)]  # a time-scaled copy's factor (samples/time_scaled.py): speeds times it
# The folds each dataset's split file defines: ETH/UCY its configured folds, SDD one fixed name, a
# generic dataset one fold named after the dataset.
SDD_FOLDS = {"sdd_trajnet": "trajnet", "sdd_raw": "paper"}


class Section(BaseModel):
    """A closed mapping of ``params.yaml``: strict types, finite numbers, no unknown keys."""

    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False)


def _each_once(section: Section, keys: tuple[str, ...], prefix: str = "") -> None:
    """No entry twice in any of ``section``'s list fields ``keys`` (``prefix``: the section's path in messages)."""
    for key in keys:
        values = getattr(section, key)
        if len(set(values)) != len(values):
            raise ValueError(f"{prefix}{key}: an entry appears twice ({values})")


# --- data (stage ingest) --------------------------------------------------------------------------


class SceneEntry(Section):
    """One split-file name prefix of ETH/UCY."""

    scene: Text
    view: Text


class Limits(Section):
    """Coordinates and step speeds beyond these stop ingest and predict."""

    world_bound_m: float = Field(gt=0)
    max_speed_mps: float = Field(gt=0)


class SceneChecks(Section):
    """Geometry that cannot be right stops ingest and predict."""

    min_share_in_image: float = Field(gt=0, le=1)
    min_image_px: int = Field(ge=1)


class DataBase(Section):
    """Settings every dataset reader has."""

    root: Text
    frames_per_step: int = Field(ge=1, le=MAX_FRAMES_PER_STEP)
    seconds_per_step: float = Field(gt=0)
    limits: Limits
    scene_checks: SceneChecks
    regenerate_splits: bool


class EthUcyData(DataBase):
    """The ETH/UCY reader (Social-GAN leave-one-out split files)."""

    splits_dir: Text
    folds: list[Name] = Field(min_length=1)
    image: Text
    homography: Text
    scenes: dict[Text, SceneEntry] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique_folds(self) -> EthUcyData:
        """`data.eth_ucy.folds` lists each fold once."""
        if len(set(self.folds)) != len(self.folds):
            raise ValueError(f"folds: lists a fold twice: {self.folds}")
        return self


def _image_pattern(pattern: str) -> str:
    """An SDD image path may use only the ``{scene}`` and ``{video}`` placeholders."""
    try:
        names = {name for _, name, _, _ in string.Formatter().parse(pattern) if name is not None}
    except ValueError as exc:
        raise ValueError(f"image: {exc}") from None
    if names - {"scene", "video"}:
        raise ValueError(f"image: unknown placeholder(s) {sorted(names - {'scene', 'video'})}; known: {{scene}}, {{video}}")
    return pattern


class SddTrajnetData(DataBase):
    """The SDD TrajNet reader (one 8 + 12 step segment per track id)."""

    split_dir: Text
    splits: list[Name] = Field(min_length=1)
    ratio_file: Text
    ratio_version: Text
    image: Text
    agent_type: Text
    segment_steps: int = Field(ge=2, le=2 * MAX_WINDOW_STEPS)

    @model_validator(mode="after")
    def _checks(self) -> SddTrajnetData:
        """`data.sdd_trajnet.image` uses only the `{scene}` and `{video}` placeholders; `splits` lists each split once."""
        _image_pattern(self.image)
        if len(set(self.splits)) != len(self.splits):
            raise ValueError(f"splits: lists a split twice: {self.splits}")
        return self


class VideoSplit(Section):
    """The seeded split of whole SDD videos (the paper's 4:1 train/test protocol).

    The training share, (1 - test_fraction) * (1 - val_fraction), is then always above zero.
    """

    test_fraction: float = Field(gt=0, lt=1)
    val_fraction: float = Field(gt=0, lt=1)
    seed: Seed


class SddRawData(DataBase):
    """The raw SDD box annotations (the paper's protocol)."""

    annotations_glob: Text
    scales_file: Text
    image: Text
    split: VideoSplit

    @model_validator(mode="after")
    def _checks(self) -> SddRawData:
        """`data.sdd_raw.image` uses only the `{scene}` and `{video}` placeholders."""
        _image_pattern(self.image)
        return self


class GenericData(DataBase):
    """A dataset in the generic format (your own data: `<root>/dataset.yaml` and one folder per recording
    with `tracks.csv` or `tracks.parquet`, its scene image and homography; docs/your_own_data.md).

    Its recordings' own rate is in `dataset.yaml`; ingest resamples every track onto this grid, so
    the ingested frames count steps of `seconds_per_step` and `frames_per_step` is 1."""

    format: Literal["generic"]

    @model_validator(mode="after")
    def _one_frame_per_step(self) -> GenericData:
        """A generic dataset lives under `data/raw/` (what stages `ingest` and `patches` depend on), and its
        ingested frames are its resampled steps: `frames_per_step` is 1."""
        if not self.root.startswith("data/raw/") or ".." in self.root.split("/"):
            raise ValueError(f"root: a generic dataset's folder must be under data/raw/ (the stages ingest and patches depend on data/raw), found {self.root}")
        if self.frames_per_step != 1:
            raise ValueError(f"frames_per_step: a generic dataset's ingested frames count resampled steps, so it must be 1, found {self.frames_per_step}")
        return self


class Data(Section):
    """Raw data readers (stage `ingest`). Paths are relative to the repository root. Every other key
    is a generic dataset (`GenericData`), added by its own `conf/data/<name>.yaml`."""

    model_config = ConfigDict(strict=True, extra="allow", allow_inf_nan=False)
    __pydantic_extra__: dict[DatasetName, GenericData]

    eth_ucy: EthUcyData
    sdd_trajnet: SddTrajnetData
    sdd_raw: SddRawData

    def names(self) -> list[str]:
        """Every configured dataset, the built-in ones first."""
        return [*BUILTIN_DATASETS, *(self.model_extra or {})]

    def of(self, dataset: str) -> DataBase:
        """The settings of one dataset."""
        return getattr(self, dataset)


# --- windows, fields, patches (per dataset) -------------------------------------------------------

T = TypeVar("T")


class PerDataset(Section, Generic[T]):
    """The same settings for each dataset: the three built-in ones, and each generic one (`data`)."""

    model_config = ConfigDict(strict=True, extra="allow", allow_inf_nan=False)
    __pydantic_extra__: dict[DatasetName, T]

    eth_ucy: T
    sdd_trajnet: T
    sdd_raw: T


class Windows(Section):
    """Benchmark samples of one dataset (stage `windows`).

    `scene` windows slide over each file's frame grid and need `stride` and `min_agents`;
    `segment` windows (SDD TrajNet) take each track as one segment and have neither.
    """

    protocol: Literal["scene", "segment"]
    obs_len: int = Field(ge=2, le=MAX_WINDOW_STEPS)
    pred_len: int = Field(ge=1, le=MAX_WINDOW_STEPS)
    stride: int | None = Field(default=None, ge=1, le=MAX_STRIDE)
    min_agents: int | None = Field(default=None, ge=1, le=MAX_MIN_AGENTS)
    target_types: list[Text] | None = Field(default=None, min_length=1)

    @model_validator(mode="after")
    def _protocol_keys(self) -> Windows:
        """`protocol: scene` needs `stride` and `min_agents` (`target_types` is optional); `protocol: segment` takes none of the three."""
        scene_only = {"stride": self.stride, "min_agents": self.min_agents, "target_types": self.target_types}
        if self.protocol == "scene":
            for key in ("stride", "min_agents"):
                if scene_only[key] is None:
                    raise ValueError(f"{key}: missing key (the scene protocol needs it)")
        else:
            for key, value in scene_only.items():
                if value is not None:
                    raise ValueError(f"{key}: only the scene protocol takes it")
        return self


class Geometry(Section):
    """The agent-frame patch: its grid, scale, and where the agent sits in it."""

    height_cells: int = Field(ge=1)
    width_cells: int = Field(ge=1)
    metres_per_cell: float = Field(gt=0)
    agent_col: float = Field(ge=0)
    agent_row: float = Field(ge=0)
    heading: Literal["last_step", "net_past", "least_squares"]
    heading_steps: int = Field(ge=2)
    world_y: Literal["up", "down"] = Field(default="up")

    @model_validator(mode="after")
    def _agent_inside(self) -> Geometry:
        """The agent sits inside its patch: `agent_col` < `width_cells`, `agent_row` < `height_cells`."""
        if self.agent_col >= self.width_cells:
            raise ValueError(f"agent_col: must be below width_cells ({self.width_cells}), found {self.agent_col}")
        if self.agent_row >= self.height_cells:
            raise ValueError(f"agent_row: must be below height_cells ({self.height_cells}), found {self.agent_row}")
        if self.heading_steps != 2 and self.heading != "least_squares":
            raise ValueError(f"heading_steps: only the least_squares heading uses it (heading is {self.heading}), found {self.heading_steps}")
        return self


class Fields(Section):
    """Potential labels and dense fields of one dataset (stage `label`)."""

    geometry: Geometry
    width_cells: float = Field(gt=0)
    neighbour_radius_m: float = Field(gt=0)
    stopped_speed_mps: float = Field(gt=0)
    chunk_targets: int = Field(ge=1)
    workers: int = Field(ge=1)


class Environment(Section):
    """The environment training set: patches over the walked area and the pieces crossing them left to right."""

    centre_grid_m: float = Field(gt=0)
    min_points: int = Field(ge=1)
    max_centres: int = Field(ge=1)
    rotations: int = Field(ge=1)
    max_angle_deg: float = Field(gt=0, le=180)
    min_net_u_fraction: float = Field(ge=0, le=1)
    require_entry_exit: bool
    min_inside_points: int = Field(ge=2)
    max_pieces_per_patch: int = Field(ge=1)
    seed: Seed


class Patches(Section):
    """Agent-frame image patches and the environment training set of one dataset (stage `patches`)."""

    border_value: int = Field(ge=0, le=255)
    chunk_patches: int = Field(ge=1)
    environment: Environment


# --- figures ---------------------------------------------------------------------------------------


class FieldFigure(Section):
    """One picture of the stored fields."""

    kind: Literal["environment", "inertial", "social"]
    dataset: DatasetName
    source_file: Text


class PredictionExample(Section):
    """One picture of a trained fold's predictions. `benchmark` and `dataset` are interpolated from
    `evaluations` in conf/profile/ (the stage's data and model deps)."""

    kind: Literal["long", "turn", "social"]
    fold: Name
    source_file: Text
    benchmark: Name
    dataset: DatasetName


class Predictions(Section):
    """Predictions of the trained networks (stage `prediction_figures`)."""

    k_samples: int = Field(ge=1)
    seed: Seed
    examples: dict[Name, PredictionExample]


class SocialFigure(Section):
    """The social force of a fold's trained rho (stage `social_figure`): a meeting and a following case, and |F| against neighbour distance."""

    fold: Name
    model: Literal["stagewise", "full"]
    max_targets: int | None = Field(ge=1)
    bin_m: float = Field(gt=0)
    max_distance_m: float = Field(gt=0)

    @model_validator(mode="after")
    def _whole_bins(self) -> SocialFigure:
        """`max_distance_m` is a whole number (at least 1) of `bin_m`."""
        bins = self.max_distance_m / self.bin_m
        if round(bins) < 1 or abs(bins - round(bins)) > 1e-9:
            raise ValueError(f"max_distance_m: {self.max_distance_m} is not a whole number of bin_m ({self.bin_m})")
        return self


class Figures(Section):
    """Pictures of the representation and of trained predictions."""

    fields: dict[Name, FieldFigure] = Field(min_length=1)
    predictions: Predictions
    social: SocialFigure


# --- evaluation ------------------------------------------------------------------------------------


class CvmS(Section):
    """CVM-S (Schoeller et al. 2020)."""

    heading_sigma_deg: float = Field(gt=0)


class Benchmark(Section):
    """How one benchmark measures errors."""

    split: Name
    coordinates: Literal["xy", "uv"]
    unit: Text


class EvalDataset(Section):
    """Per-dataset error scale and extra horizons."""

    pixel_scale: float = Field(default=1.0, gt=0)
    horizons_s: list[Annotated[float, Field(gt=0)]] = Field(default=[])


class Subsets(Section):
    """Interaction subsets of the test targets, from observed data only (a neighbour: another member of the window present at the last observed step, and for velocities the step before it)."""

    near_radius_m: float = Field(gt=0)
    approach_min_distance_m: float = Field(gt=0)
    closing_speed_mps: float = Field(ge=0)
    approach_radius_m: float = Field(gt=0)


SamplerName = Literal["iid", "qmc", "profile", "modes", "mixture", "endpoint"]  # `potential_field.prediction.samplers.SAMPLERS` (a test keeps them equal)
SAMPLER_KEYS = {"iid": (), "qmc": ("temperature",), "profile": ("turn_scale", "accel_scale"), "modes": ("spread",), "mixture": ("component_share", "heading_correlation"), "endpoint": ("candidates", "iterations", "representative", "temperature", "turn_scale", "accel_scale")}


class Sampler(Section):
    """How the K samples are drawn from the fields (conf/sampler/, `potential_field.prediction.samplers`); each sampler takes its own keys only."""

    name: SamplerName
    social_force: bool
    component_share: float | None = Field(default=None, ge=0, le=1)
    heading_correlation: float | None = Field(default=None, ge=0, le=1)
    candidates: int | None = Field(default=None, ge=1)
    iterations: int | None = Field(default=None, ge=0)
    representative: Literal["medoid", "mean"] | None = Field(default=None)
    turn_scale: float | None = Field(default=None, ge=0, le=10)
    accel_scale: float | None = Field(default=None, ge=0, le=10)
    temperature: float | None = Field(default=None, gt=0, le=10)
    spread: float | None = Field(default=None, ge=0, le=10)

    @model_validator(mode="after")
    def _own_keys(self) -> Sampler:
        """`name` decides which keys are set: its own, all of them, and no other's."""
        own = SAMPLER_KEYS[self.name]
        for key in sorted({k for keys in SAMPLER_KEYS.values() for k in keys}):
            given = getattr(self, key) is not None
            if given and key not in own:
                raise ValueError(f"{key}: not a key of the {self.name} sampler (its keys: {', '.join(own) or 'none'})")
            if not given and key in own:
                raise ValueError(f"{key}: the {self.name} sampler needs it")
        return self


class Eval(Section):
    """Evaluation (stages `evaluate`, `report`): every method on the same test targets."""

    methods: list[Method] = Field(min_length=1)
    k_samples: int = Field(ge=1)
    cvm_s: CvmS
    collision_radius_m: float = Field(gt=0)
    group_collision_radius_m: float = Field(gt=0)
    subsets: Subsets
    coverage_horizons_s: list[Annotated[float, Field(gt=0)]] = Field(min_length=1)
    batch_size: int = Field(ge=1)
    seed: Seed
    benchmarks: dict[Name, Benchmark] = Field(min_length=1)
    datasets: dict[DatasetName, EvalDataset]

    @model_validator(mode="after")
    def _unique_methods(self) -> Eval:
        """`eval.methods` lists each method once."""
        if len(set(self.methods)) != len(self.methods):
            raise ValueError(f"methods: lists a method twice: {self.methods}")
        return self


# --- networks and training -------------------------------------------------------------------------


class UNetBlock(Section):
    """A U-Net; the patch sides must be divisible by stem_stride * 2**depth."""

    base_width: int = Field(ge=1)
    depth: int = Field(ge=0)
    stem_stride: int = Field(ge=1, le=2)  # an int, not Literal[1, 2]: a literal takes true for 1


class SocialModel(UNetBlock):
    """rho: social input channels (from the neighbours' observed states) -> G force maps."""

    inputs: list[SocialInput] = Field(min_length=1)
    future_steps: list[Annotated[int, Field(ge=0)]] = Field(min_length=1)
    sigma_cells: float = Field(gt=0)
    max_neighbours: int = Field(ge=1)
    force_groups: int = Field(ge=1)

    @model_validator(mode="after")
    def _unique_inputs(self) -> SocialModel:
        """`model.social.inputs` lists each family once."""
        if len(set(self.inputs)) != len(self.inputs):
            raise ValueError(f"inputs: lists a family twice: {self.inputs}")
        return self


class InertialModel(Section):
    """phi: observed past (agent frame) -> field of the full sample."""

    hidden: list[Annotated[int, Field(ge=1)]]
    start_channels: int = Field(ge=1)
    n_up: int = Field(ge=0)
    min_width: int = Field(ge=1)


class Chi(Section):
    """chi: fusion of the environment and inertial direction fields."""

    hidden: int = Field(ge=1)
    n_hidden_layers: int = Field(ge=1)


class ZetaModel(UNetBlock):
    """zeta_I, zeta_X: field -> unit direction + angle variance."""

    heading: Literal["vector", "angle"] = Field(default="vector")


class MotionModel(Section):
    """zeta_I, zeta_X: field -> unit direction + angle variance; chi: fusion."""

    zeta: ZetaModel
    chi: Chi
    unit_directions: bool = Field(default=DEFAULTS["model.motion"]["unit_directions"])


class SpeedModel(UNetBlock):
    """psi: inertial field -> mean and variance of the speed per future step."""

    pooled_size: int = Field(ge=1)
    hidden: list[Annotated[int, Field(ge=1)]]
    relative_to_last_speed: bool
    base_speed_steps: int = Field(ge=2)
    features: list[ObservedFamily]
    zero_head: bool = Field(default=False)
    smoothed_speed_steps: list[Annotated[int, Field(ge=2)]] = Field(default=[])  # pydantic copies a mutable default per instance

    @model_validator(mode="after")
    def _unique_features(self) -> SpeedModel:
        """`model.speed.features` lists each family once, and `smoothed_speed_steps` each k once."""
        if len(set(self.features)) != len(self.features):
            raise ValueError(f"features: lists a family twice: {self.features}")
        if len(set(self.smoothed_speed_steps)) != len(self.smoothed_speed_steps):
            raise ValueError(f"smoothed_speed_steps: lists a k twice: {self.smoothed_speed_steps}")
        return self


class EnvModel(UNetBlock):
    """kappa: scene patch -> environment field."""

    input_norm: Literal["none", "instance"] = Field(default="none")


class ModesModel(UNetBlock):
    """mu: the learned modes of fine-tuning (potentials and observed steps -> count points of the profile noise space)."""

    count: int = Field(ge=0, le=100)
    pooled_size: int = Field(ge=1)
    hidden: list[Annotated[int, Field(ge=1)]]


class Model(Section):
    """Network sizes (constructor arguments of potential_field.models), one block per network."""

    env: EnvModel
    inertial: InertialModel
    motion: MotionModel
    speed: SpeedModel
    social: SocialModel
    modes: ModesModel


class TrainCommon(Section):
    """Training settings of every network (a network's own block overrides them)."""

    seed: Seed
    batch_size: int = Field(ge=1)
    num_workers: int = Field(ge=0)
    torch_threads: int = Field(ge=1)
    lr: float = Field(gt=0)
    weight_decay: float = Field(ge=0)
    early_stopping_patience: int = Field(ge=0)
    monitor: Literal["val/loss"]
    nll_beta: float = Field(ge=0, le=1)
    log_every_n_steps: int = Field(ge=1)
    direction_min_step_m: float = Field(default=DEFAULTS["train.common"]["direction_min_step_m"], ge=0, le=2)
    time_scales: list[TimeScale] = Field(default=DEFAULTS["train.common"]["time_scales"])  # pydantic copies a mutable default per instance
    lr_schedule: Literal["constant", "cosine"] = DEFAULTS["train.common"]["lr_schedule"]
    ema_decay: float | None = Field(default=DEFAULTS["train.common"]["ema_decay"], gt=0, lt=1)
    val_epoch_samples: int | None = Field(default=DEFAULTS["train.common"]["val_epoch_samples"], ge=1)
    final_candidates: int = Field(default=DEFAULTS["train.common"]["final_candidates"], ge=1)
    env_dropout: float = Field(default=DEFAULTS["train.common"]["env_dropout"], ge=0, le=1)

    @model_validator(mode="after")
    def _distinct_scales(self) -> TrainCommon:
        if len(set(self.time_scales)) != len(self.time_scales) or 1.0 in self.time_scales:
            raise ValueError(f"time_scales: factors must be distinct and none 1 (the stored files are always trained on), found {self.time_scales}")
        return self


class FieldTraining(Section):
    """A network trained on masked fields."""

    unvisited_weight: float = Field(ge=0)


class EnvTraining(FieldTraining):
    """The environment network."""

    rotation_jitter_deg: float = Field(ge=0, le=180)
    piece_target: Literal["absolute", "relative"] = DEFAULTS["train.env"]["piece_target"]


class RolloutTraining(Section):
    """A network selected on a rolled-out ADE."""

    monitor: Literal["val/loss", "val/nll", "val/rollout_ade"]
    rollout_weight: float = Field(ge=0)


class SocialTraining(Section):
    """The social network."""

    smoothness_weight: float = Field(ge=0)
    monitor: Literal["val/loss", "val/fit", "val/rollout_ade"]
    fit_weight: float = Field(ge=0)
    rollout_weight: float = Field(ge=0)


class FinetuneTraining(Section):
    """End-to-end fine-tuning (stage `finetune@<fold>`) of zeta_I, zeta_X, chi, psi and rho through the rollout."""

    lr: float = Field(gt=0)
    monitor: Literal["val/loss", "val/ade_m", "val/fde_m", "val/ade_fde_m"]
    k_samples: int = Field(ge=1)
    k_sample_weight: float = Field(ge=0)
    stagewise_weight: float = Field(ge=0)
    smoothness_weight: float = Field(ge=0)
    modes_weight: float = Field(ge=0)


class Ablation(Section):
    """The fine-tuned models to train (`dvc exp run -S ablation=inertial`): each variant a model of its own."""

    name: Name
    variants: list[Variant] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique_variants(self) -> Ablation:
        """`ablation.variants` lists each variant once."""
        if len(set(self.variants)) != len(self.variants):
            raise ValueError(f"variants: lists a variant twice: {self.variants}")
        return self


class Budget(Section):
    """Training budget of one network."""

    max_epochs: int = Field(ge=1)
    train_samples_per_epoch: int = Field(ge=1)
    val_samples: int = Field(ge=1)
    early_stopping_patience: int | None = Field(default=None, ge=0)


class Budgets(Section):
    """Per network: epochs, training samples per epoch, validation samples (from the profile)."""

    env: Budget
    inertial: Budget
    motion: Budget
    speed: Budget
    social: Budget
    finetune: Budget


class Train(Section):
    """Training (stages `train@<fold>` and `finetune@<fold>`)."""

    common: TrainCommon
    held_out_val: dict[DatasetName, list[Text]]
    env: EnvTraining
    inertial: FieldTraining
    motion: RolloutTraining
    speed: RolloutTraining
    social: SocialTraining
    finetune: FinetuneTraining
    budget: Budgets


class Trainer(Section):
    """Lightning Trainer arguments."""

    accelerator: Literal["cpu", "gpu", "cuda", "mps", "auto"]
    devices: int = Field(ge=1)
    num_nodes: int = Field(ge=1)
    strategy: Literal["auto", "ddp", "ddp_spawn", "ddp_notebook", "ddp_find_unused_parameters_true", "fsdp", "single_device"]
    precision: Literal["64-true", "32-true", "16-true", "bf16-true", "16-mixed", "bf16-mixed"]
    deterministic: bool


class Predict(Section):
    """Limits of one `potential-field predict` call (its `--k` and the agents of its `--tracks` file), so that
    one call stays within bounded memory whatever it is given."""

    max_k: int = Field(ge=1)
    max_agents: int = Field(ge=1)


class Evaluation(Section):
    """One fold to train and evaluate."""

    benchmark: Name
    dataset: DatasetName


class Transfer(Section):
    """One cross-dataset (zero-shot) evaluation: a trained fold's networks on another fold's test targets
    (stage `transfer@<pair>`). The four derived keys are interpolated from `evaluations` in conf/profile/."""

    train: Name
    test: Name
    train_benchmark: Name
    train_dataset: DatasetName
    test_benchmark: Name
    test_dataset: DatasetName


class TransferEval(Section):
    """Cross-dataset evaluation (stages `transfer`, `report`)."""

    methods: list[Method] = Field(min_length=1)
    pairs: dict[Name, Transfer]


# --- the whole file --------------------------------------------------------------------------------


class Seeds(Section):
    """The training-seed spread (``seeds/dvc.yaml``): extra training seeds, the folds and methods they cover."""

    training: list[Seed] = Field(min_length=1)
    benchmark: Name
    dataset: DatasetName
    folds: list[Name] = Field(min_length=1)
    methods: list[Method] = Field(min_length=1)
    compare: list[Annotated[list[Method], Field(min_length=2, max_length=2)]]  # pairs (a, b)

    @model_validator(mode="after")
    def _distinct(self) -> Seeds:
        """No seed, fold or method twice; every compared method is evaluated."""
        _each_once(self, ("training", "folds", "methods"), "seeds.")
        for a, b in self.compare:
            for method in (a, b):
                if method not in self.methods:
                    raise ValueError(f"seeds.compare: {method!r} is not one of seeds.methods ({', '.join(self.methods)})")
        return self


class FieldsReport(Section):
    """The fields report (stage ``fields_report``)."""

    walking_step_m: float = Field(gt=0, le=2)


class Robustness(Section):
    """The robustness check (stage ``robustness``): validation files read at other time scales."""

    benchmark: Name
    dataset: DatasetName
    folds: list[Name] = Field(min_length=1)
    time_scales: list[TimeScale] = Field(min_length=1)
    methods: list[Method] = Field(min_length=1)
    every_nth_window: int = Field(ge=1)

    @model_validator(mode="after")
    def _distinct(self) -> Robustness:
        """No fold, factor or method twice."""
        _each_once(self, ("folds", "time_scales", "methods"))
        return self


class Params(Section):
    """The composed ``params.yaml``."""

    data: Data
    datasets: list[DatasetName]
    windows: PerDataset[Windows]
    fields: PerDataset[Fields]
    patches: PerDataset[Patches]
    figures: Figures
    fields_report: FieldsReport
    robustness: Robustness
    eval: Eval
    model: Model
    train: Train
    trainer: Trainer
    predict: Predict
    sampler: Sampler
    samplers: dict[Name, Sampler] = Field(min_length=1)
    calibrated_sampler: Name
    ablation: Ablation
    profile_name: Name
    evaluations: dict[Name, Evaluation] = Field(min_length=1)
    transfer: TransferEval
    seeds: Seeds

    @model_validator(mode="after")
    def _datasets_configured(self) -> Params:
        """`datasets` lists the keys of `data`, and `windows`, `fields`, `patches` hold exactly those datasets;
        every dataset a key names (`evaluations`, `eval.datasets`, `train.held_out_val`, `figures.fields`) is one of them."""
        names = self.data.names()
        if sorted(self.datasets) != sorted(names):
            raise ValueError(f"datasets: must list the keys of data ({', '.join(names)}), found {self.datasets}")
        for key in ("windows", "fields", "patches"):
            given = [*BUILTIN_DATASETS, *(getattr(self, key).model_extra or {})]
            for name in names:
                if name not in given:
                    raise ValueError(f"{key}.{name}: missing key (every dataset of data needs its {key} settings)")
            for name in given:
                if name not in names:
                    raise ValueError(f"{key}.{name}: not a dataset of data ({', '.join(names)})")
        named = [*((f"evaluations.{fold}.dataset", run.dataset) for fold, run in self.evaluations.items()),
                 *((f"eval.datasets.{name}", name) for name in self.eval.datasets),
                 *((f"train.held_out_val.{name}", name) for name in self.train.held_out_val),
                 *((f"figures.fields.{name}.dataset", figure.dataset) for name, figure in self.figures.fields.items())]  # fmt: skip
        for key, name in named:
            if name not in names:
                raise ValueError(f"{key}: {name!r} is not a dataset of data ({', '.join(names)})")
        return self

    @model_validator(mode="after")
    def _folds_exist(self) -> Params:
        """Each `evaluations.<name>`: its `benchmark` is a key of `eval.benchmarks`, and the name is a fold of its
        dataset's split file (`eth_ucy`: one of `data.eth_ucy.folds`; `sdd_trajnet`: `trajnet`; `sdd_raw`: `paper`;
        a generic dataset: its own name)."""
        for fold, run in self.evaluations.items():
            if run.benchmark not in self.eval.benchmarks:
                raise ValueError(f"evaluations.{fold}.benchmark: {run.benchmark!r} is not a key of eval.benchmarks ({', '.join(self.eval.benchmarks)})")
            if run.dataset not in self.data.names():
                continue  # _datasets_configured names it
            folds = self.data.eth_ucy.folds if run.dataset == "eth_ucy" else [SDD_FOLDS.get(run.dataset, run.dataset)]
            if fold not in folds:
                raise ValueError(f"evaluations.{fold}: {run.dataset}'s split file has no fold {fold!r} (it has: {', '.join(folds)})")
        return self

    @model_validator(mode="after")
    def _predict_default_k(self) -> Params:
        """`eval.k_samples`, the `--k` of `potential-field predict` when none is given, is at most `predict.max_k`."""
        if self.eval.k_samples > self.predict.max_k:
            raise ValueError(f"eval.k_samples: {self.eval.k_samples} is above predict.max_k ({self.predict.max_k}), the default --k of predict")
        return self

    @model_validator(mode="after")
    def _enough_candidates(self) -> Params:
        """An endpoint sampler draws at least `eval.k_samples` candidates."""
        for key, cfg in [("sampler", self.sampler), *((f"samplers.{name}", c) for name, c in self.samplers.items())]:
            if cfg.name == "endpoint" and cfg.candidates < self.eval.k_samples:
                raise ValueError(f"{key}.candidates: {cfg.candidates} is below eval.k_samples ({self.eval.k_samples})")
        return self

    @model_validator(mode="after")
    def _calibrated_is_compared(self) -> Params:
        """`calibrated_sampler` is a key of `samplers` (its row `pf:<key>` is the calibrated one)."""
        if self.calibrated_sampler not in self.samplers:
            raise ValueError(f"calibrated_sampler: {self.calibrated_sampler!r} is not a key of samplers ({', '.join(self.samplers)})")
        return self

    @model_validator(mode="after")
    def _modes_to_sample(self) -> Params:
        """A modes sampler needs a model with learned modes, and K a multiple of their count."""
        count = self.model.modes.count
        for key, cfg in [("sampler", self.sampler), *((f"samplers.{name}", c) for name, c in self.samplers.items())]:
            if cfg.name == "modes" and (count == 0 or self.eval.k_samples % count):
                raise ValueError(f"{key}: the modes sampler needs model.modes.count > 0 dividing eval.k_samples ({self.eval.k_samples}), found {count}")
        return self

    @model_validator(mode="after")
    def _examples_exist(self) -> Params:
        """Each `figures.predictions.examples.<name>.fold` is a key of `evaluations`, with its benchmark and dataset."""
        for name, example in self.figures.predictions.examples.items():
            if example.fold not in self.evaluations:
                raise ValueError(f"figures.predictions.examples.{name}.fold: {example.fold!r} is not a key of evaluations ({', '.join(self.evaluations)})")
            run = self.evaluations[example.fold]
            for key, value in (("benchmark", run.benchmark), ("dataset", run.dataset)):
                if getattr(example, key) != value:
                    raise ValueError(f"figures.predictions.examples.{name}.{key}: must be evaluations.{example.fold}.{key} ({value}), found {getattr(example, key)}")
        return self

    @model_validator(mode="after")
    def _segments_fit(self) -> Params:
        """With `windows.sdd_trajnet.protocol: segment`, its `obs_len + pred_len` equals `data.sdd_trajnet.segment_steps`."""
        segment = self.windows.sdd_trajnet
        if segment.protocol == "segment" and segment.obs_len + segment.pred_len != self.data.sdd_trajnet.segment_steps:
            raise ValueError(
                f"windows.sdd_trajnet: obs_len + pred_len ({segment.obs_len + segment.pred_len}) must equal "
                f"data.sdd_trajnet.segment_steps ({self.data.sdd_trajnet.segment_steps})"
            )
        return self

    @model_validator(mode="after")
    def _horizons_inside(self) -> Params:
        """Each `eval.datasets.<dataset>.horizons_s` lies within the prediction: from one step
        (`data.<dataset>.seconds_per_step`) to `windows.<dataset>.pred_len` steps."""
        for dataset, cfg in self.eval.datasets.items():
            if dataset not in self.data.names():
                continue  # _datasets_configured names it
            seconds, steps = self.data.of(dataset).seconds_per_step, getattr(self.windows, dataset).pred_len
            for horizon in cfg.horizons_s:
                if not seconds - 1e-9 <= horizon <= steps * seconds + 1e-9:
                    raise ValueError(f"eval.datasets.{dataset}.horizons_s: {horizon} s is outside the prediction ({seconds} s to {steps * seconds:g} s)")
        return self

    @model_validator(mode="after")
    def _force_groups_fit(self) -> Params:
        """`model.social.force_groups` is at most `windows.<dataset>.pred_len` of every dataset in `evaluations`."""
        for dataset in sorted({run.dataset for run in self.evaluations.values()}):
            groups, steps = self.model.social.force_groups, getattr(self.windows, dataset).pred_len
            if groups > steps:
                raise ValueError(f"model.social.force_groups: {groups} is above windows.{dataset}.pred_len ({steps})")
        return self

    @model_validator(mode="after")
    def _steps_fit_the_past(self) -> Params:
        """`fields.<dataset>.geometry.heading_steps` is at most `windows.<dataset>.obs_len`, and so is
        `model.speed.base_speed_steps` and each of `model.speed.smoothed_speed_steps` for every dataset in `evaluations`."""
        for dataset in self.data.names():
            steps, obs_len = getattr(self.fields, dataset).geometry.heading_steps, getattr(self.windows, dataset).obs_len
            if steps > obs_len:
                raise ValueError(f"fields.{dataset}.geometry.heading_steps: {steps} is above windows.{dataset}.obs_len ({obs_len})")
        for dataset in sorted({run.dataset for run in self.evaluations.values()}):
            steps, obs_len = self.model.speed.base_speed_steps, getattr(self.windows, dataset).obs_len
            if steps > obs_len:
                raise ValueError(f"model.speed.base_speed_steps: {steps} is above windows.{dataset}.obs_len ({obs_len})")
            if any(k > obs_len for k in self.model.speed.smoothed_speed_steps):
                raise ValueError(f"model.speed.smoothed_speed_steps: {self.model.speed.smoothed_speed_steps} has a k above windows.{dataset}.obs_len ({obs_len})")
        return self

    @model_validator(mode="after")
    def _grids_fit_networks(self) -> Params:
        """The patch grid (`fields.<dataset>.geometry`) of every dataset in `evaluations` is divisible by
        `stem_stride * 2**depth` of `model.env`, `model.motion.zeta`, `model.speed` and `model.social`, and by
        `2**n_up` of `model.inertial`; `model.speed.pooled_size` is at most the side of psi's deepest map
        there (the smaller patch side / (stem_stride * 2**depth)): a larger pool only copies its cells."""
        nets = {"model.env": self.model.env, "model.motion.zeta": self.model.motion.zeta, "model.speed": self.model.speed, "model.social": self.model.social}
        factors = {key: net.stem_stride * 2**net.depth for key, net in nets.items()} | {"model.inertial": 2**self.model.inertial.n_up}
        for dataset in sorted({run.dataset for run in self.evaluations.values()}):
            grid = getattr(self.fields, dataset).geometry
            for key, factor in factors.items():
                if grid.height_cells % factor or grid.width_cells % factor:
                    raise ValueError(
                        f"fields.{dataset}.geometry: the {grid.height_cells} x {grid.width_cells} patch is not divisible by {factor}, "
                        f"which {key} needs (stem_stride * 2**depth, or 2**n_up)"
                    )
            deepest = min(grid.height_cells, grid.width_cells) // factors["model.speed"]
            if self.model.speed.pooled_size > deepest:
                raise ValueError(
                    f"model.speed.pooled_size: {self.model.speed.pooled_size} is above the side of psi's deepest map ({deepest} for the "
                    f"{grid.height_cells} x {grid.width_cells} patch of fields.{dataset}.geometry: patch / (stem_stride * 2**depth))"
                )
        return self

    @model_validator(mode="after")
    def _seeds_fit(self) -> Params:
        """`seeds.folds` are keys of `evaluations` of the benchmark `seeds.benchmark` and dataset `seeds.dataset`; `seeds.training` leaves out
        `train.common.seed` (the default pipeline's run, which the summary reads as the first seed)."""
        for fold in self.seeds.folds:
            if fold not in self.evaluations:
                raise ValueError(f"seeds.folds: {fold!r} is not a key of evaluations ({', '.join(self.evaluations)})")
            if self.evaluations[fold].benchmark != self.seeds.benchmark:
                raise ValueError(f"seeds.folds: {fold!r} is a fold of {self.evaluations[fold].benchmark}, not of seeds.benchmark ({self.seeds.benchmark})")
            if self.evaluations[fold].dataset != self.seeds.dataset:
                raise ValueError(f"seeds.folds: {fold!r} is a fold of dataset {self.evaluations[fold].dataset}, not of seeds.dataset ({self.seeds.dataset})")
        if self.train.common.seed in self.seeds.training:
            raise ValueError(f"seeds.training: {self.train.common.seed} is train.common.seed, the default pipeline's run")
        return self

    @model_validator(mode="after")
    def _robustness_fits(self) -> Params:
        """`robustness.folds` are keys of `evaluations` of the benchmark `robustness.benchmark` and dataset
        `robustness.dataset`, a dataset windowed by the scene protocol (a TrajNet segment cannot be resampled)."""
        cfg = self.robustness
        for fold in cfg.folds:
            if fold not in self.evaluations:
                raise ValueError(f"robustness.folds: {fold!r} is not a key of evaluations ({', '.join(self.evaluations)})")
            run = self.evaluations[fold]
            if (run.benchmark, run.dataset) != (cfg.benchmark, cfg.dataset):
                raise ValueError(f"robustness.folds: {fold!r} is a fold of {run.benchmark} on {run.dataset}, not of robustness.benchmark and dataset ({cfg.benchmark} on {cfg.dataset})")
        if cfg.dataset in self.data.names() and getattr(self.windows, cfg.dataset).protocol != "scene":
            raise ValueError(f"robustness.dataset: {cfg.dataset!r} is windowed by the {getattr(self.windows, cfg.dataset).protocol} protocol; time scaling needs the scene protocol")
        return self

    @model_validator(mode="after")
    def _transfers_fit(self) -> Params:
        """Each `transfer.pairs.<pair>`: both folds are keys of `evaluations` and its derived keys agree with them;
        the two datasets share the patch geometry (`fields.<dataset>.geometry`: the test targets' patches feed the
        trained networks as they are) and `obs_len`, and the networks predict at least the test's `pred_len` steps
        (their first `pred_len` are scored)."""
        for pair, cfg in self.transfer.pairs.items():
            for side in ("train", "test"):
                fold = getattr(cfg, side)
                if fold not in self.evaluations:
                    raise ValueError(f"transfer.pairs.{pair}.{side}: {fold!r} is not a key of evaluations ({', '.join(self.evaluations)})")
                run = self.evaluations[fold]
                for key, value in (("benchmark", run.benchmark), ("dataset", run.dataset)):
                    if getattr(cfg, f"{side}_{key}") != value:
                        raise ValueError(f"transfer.pairs.{pair}.{side}_{key}: must be evaluations.{fold}.{key} ({value}), found {getattr(cfg, f'{side}_{key}')}")
            train, test = cfg.train_dataset, cfg.test_dataset
            if train not in self.data.names() or test not in self.data.names():
                continue  # _datasets_configured names it
            # world_y may differ: it is how each dataset's world maps onto the same agent frame (+v the agent's left)
            patch_of = lambda name: getattr(self.fields, name).geometry.model_dump(exclude={"world_y"})  # noqa: E731
            if patch_of(train) != patch_of(test):
                raise ValueError(f"transfer.pairs.{pair}: fields.{train}.geometry and fields.{test}.geometry differ (the networks read the test patches as they are)")
            train_windows, test_windows = getattr(self.windows, train), getattr(self.windows, test)
            if train_windows.obs_len != test_windows.obs_len:
                raise ValueError(f"transfer.pairs.{pair}: windows.{train}.obs_len ({train_windows.obs_len}) and windows.{test}.obs_len ({test_windows.obs_len}) differ")
            if train_windows.pred_len < test_windows.pred_len:
                raise ValueError(f"transfer.pairs.{pair}: the networks predict windows.{train}.pred_len = {train_windows.pred_len} steps, fewer than windows.{test}.pred_len = {test_windows.pred_len}")
        return self
