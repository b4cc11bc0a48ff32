"""The schema of ``params.yaml``: every key's type, range and meaning, in one place (pydantic v2).

`potential_field.config.load_params` validates the composed configuration against `Params` at the
start of every stage and in `make params`, so a bad value stops with one line naming the key before
any work. Models are strict (``"10"`` is not a number, ``1`` not a boolean, ``10.0`` not an
integer), reject ``inf``/``nan``, and reject unknown keys: a misspelt key in ``params.yaml`` or a
``+new.key`` override is an error, not a silently ignored setting. Open maps (folds to evaluate,
figures, scene prefixes, held-out files) are ``dict[str, Model]``. A rule that ties one key to
another (the agent inside its patch, a horizon within the prediction) is a validator whose
message starts with the key it blames. ``docs/configuration.md`` is generated from this module
(`potential_field.params_docs`).
"""

from __future__ import annotations

import string
from typing import Annotated, Generic, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, model_validator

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


class DatasetKey:
    """Marks a name that must be a key of `data` (docs/configuration.md writes it `<dataset>`)."""


DatasetName = Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9][A-Za-z0-9_-]*$"), DatasetKey()]
Seed = Annotated[int, Field(ge=0, description="Random seed (NumPy and torch take non-negative seeds).")]
# The folds each dataset's split file defines: ETH/UCY its configured folds, SDD one fixed name, a
# generic dataset one fold named after the dataset.
SDD_FOLDS = {"sdd_trajnet": "trajnet", "sdd_raw": "paper"}


class Section(BaseModel):
    """A closed mapping of ``params.yaml``: strict types, finite numbers, no unknown keys."""

    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False)


# --- data (stage ingest) --------------------------------------------------------------------------


class SceneEntry(Section):
    """One split-file name prefix of ETH/UCY."""

    scene: Text = Field(description="Benchmark scene the file belongs to.")
    view: Text = Field(description="Camera view folder under `root` (its image and homography).")


class Limits(Section):
    """Coordinates and step speeds beyond these stop ingest and predict."""

    world_bound_m: float = Field(gt=0, description="Largest accepted |x| and |y|, meters (SDD raw: of every box corner).")
    max_speed_mps: float = Field(gt=0, description="Largest accepted speed between two consecutive kept steps, m/s.")


class SceneChecks(Section):
    """Geometry that cannot be right stops ingest and predict."""

    min_share_in_image: float = Field(gt=0, le=1, description="Share of each file's track points that must map into its scene image.")
    min_image_px: int = Field(ge=1, description="Smallest accepted image side, pixels (a pixel per patch cell).")


class DataBase(Section):
    """Settings every dataset reader has."""

    root: Text = Field(description="Folder of the raw dataset, relative to the repository root.")
    frames_per_step: int = Field(ge=1, description="Video frames between two trajectory steps.")
    seconds_per_step: float = Field(gt=0, description="Seconds between two trajectory steps.")
    limits: Limits
    scene_checks: SceneChecks
    regenerate_splits: bool = Field(description="true: ingest may rewrite a committed `_splits.json` that would change (false: that stops ingest).")


class EthUcyData(DataBase):
    """The ETH/UCY reader (Social-GAN leave-one-out split files)."""

    splits_dir: Text = Field(description="Social-GAN leave-one-out split files: `<fold>/{train,val,test}/*.txt`.")
    folds: list[Name] = Field(min_length=1, description="Leave-one-out folds to ingest (folders of `splits_dir`).")
    image: Text = Field(description="Scene image file name inside each view folder.")
    homography: Text = Field(description="Image-to-world homography file inside each view folder ([x, y, 1] ~ H [u, v, 1]).")
    scenes: dict[Text, SceneEntry] = Field(min_length=1, description="Split-file name prefix -> benchmark scene and camera view folder.")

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

    split_dir: Text = Field(description="TrajNet split files `{train,test}/<scene>_<N>.txt`: frame id x y, meters = px * Ratio.")
    splits: list[Name] = Field(min_length=1, description="Split folders of `split_dir` to read.")
    ratio_file: Text = Field(description="TrajNet's table of meters per pixel of each video.")
    ratio_version: Text = Field(description="Which Ratio column of `ratio_file` to use.")
    image: Text = Field(description="Scene image path under `root`, with `{scene}` and `{video}` placeholders.")
    agent_type: Text = Field(description="Agent type recorded for every TrajNet track.")
    segment_steps: int = Field(ge=2, description="Steps of every TrajNet segment (windows' obs_len + pred_len).")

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

    test_fraction: float = Field(gt=0, lt=1, description="Share of the videos held out for testing.")
    val_fraction: float = Field(gt=0, lt=1, description="Share of the remaining training videos held out for model selection.")
    seed: Seed


class SddRawData(DataBase):
    """The raw SDD box annotations (the paper's protocol)."""

    annotations_glob: Text = Field(description="Glob of the annotation files under `root`.")
    scales_file: Text = Field(description="Meters per pixel of each video (equals TrajNet's Ratio A where that exists).")
    image: Text = Field(description="Scene image path under `root`, with `{scene}` and `{video}` placeholders.")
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

    format: Literal["generic"] = Field(description="`generic`: read by `potential_field.data.generic` (a key of `data` other than the three built-in datasets).")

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

    protocol: Literal["scene", "segment"] = Field(description="`scene`: windows slide over each file's frame grid; `segment`: every track is one window.")
    obs_len: int = Field(ge=2, description="Observed steps (the inertial network needs two for a displacement).")
    pred_len: int = Field(ge=1, description="Predicted steps.")
    stride: int | None = Field(default=None, ge=1, description="Steps a scene window's start advances (scene protocol only).")
    min_agents: int | None = Field(default=None, ge=1, description="Agents present in every step for a scene window to count (scene protocol only).")
    target_types: list[Text] | None = Field(default=None, min_length=1, description="Agent types that can be targets; the others are neighbours only (scene protocol only; all types when absent).")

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

    height_cells: int = Field(ge=1, description="Patch height H, cells.")
    width_cells: int = Field(ge=1, description="Patch width W, cells.")
    metres_per_cell: float = Field(gt=0, description="Cell side, meters.")
    agent_col: float = Field(ge=0, description="Column of the last observed position, cells; below width_cells.")
    agent_row: float = Field(ge=0, description="Row of the last observed position, cells; below height_cells.")
    heading: Literal["last_step", "net_past", "least_squares"] = Field(
        description="Which past motion points along +u: the last observed step, last minus first position, or the least-squares velocity over the last heading_steps positions."
    )
    heading_steps: int = Field(ge=2, description="k: the observed positions the least_squares heading fits (2 = the last step; at most windows.<dataset>.obs_len).")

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
    width_cells: float = Field(gt=0, description="Trajectory width w, cells: cells within w/2 of the polyline are visited.")
    neighbour_radius_m: float = Field(gt=0, description="Neighbours within this distance of the target at the last observed step count, meters.")
    stopped_speed_mps: float = Field(gt=0, description="Observed feature `stopped`: the last observed step slower than this, m/s (x data.<dataset>.seconds_per_step).")
    chunk_targets: int = Field(ge=1, description="Targets per vectorised chunk (bounds memory; the unit of parallel work).")
    workers: int = Field(ge=1, description="Labelling processes (1: in-process); the outputs do not depend on it.")


class Environment(Section):
    """The environment training set: patches over the walked area and the pieces crossing them left to right."""

    centre_grid_m: float = Field(gt=0, description="Candidate patch centres: squares of this side over the walked area, meters.")
    min_points: int = Field(ge=1, description="Trajectory points a square needs to become a candidate centre.")
    max_centres: int = Field(ge=1, description="Centres kept per source file, drawn with `seed`.")
    rotations: int = Field(ge=1, description="Rotations of each patch, 360 / rotations degrees apart.")
    max_angle_deg: float = Field(gt=0, le=180, description="A piece's net motion must be within this angle of +u, degrees.")
    min_net_u_fraction: float = Field(ge=0, le=1, description="... and cover at least this share of the patch width along +u.")
    require_entry_exit: bool = Field(description="Pieces must enter and leave the patch (false: tracks may start or end inside).")
    min_inside_points: int = Field(ge=2, description="Track points a piece needs inside the patch.")
    max_pieces_per_patch: int = Field(ge=1, description="Random (seeded) pieces kept per rotated patch: bounds disk use.")
    seed: Seed


class Patches(Section):
    """Agent-frame image patches and the environment training set of one dataset (stage `patches`)."""

    border_value: int = Field(ge=0, le=255, description="Fill (0-255, every channel) of patch cells outside the scene image.")
    chunk_patches: int = Field(ge=1, description="Patches per warp batch (bounds memory).")
    environment: Environment


# --- figures ---------------------------------------------------------------------------------------


class FieldFigure(Section):
    """One picture of the stored fields."""

    kind: Literal["environment", "inertial", "social"] = Field(description="Which field the picture shows.")
    dataset: DatasetName = Field(description="Dataset (a key of `data`) the source file belongs to.")
    source_file: Text = Field(description="Source file (as in the dataset's split file) the example is drawn from.")


class PredictionExample(Section):
    """One picture of a trained fold's predictions."""

    kind: Literal["long", "turn", "social"] = Field(description="Which target is drawn: the longest path, the sharpest turn, or the most neighbours (its force: stage `social_figure`).")
    fold: Name = Field(description="Fold (a key of `evaluations`) whose networks predict.")
    source_file: Text = Field(description="Test file the target is drawn from.")


class Predictions(Section):
    """Predictions of the trained networks (stage `prediction_figures`)."""

    k_samples: int = Field(ge=1, description="Samples drawn per example.")
    seed: Seed
    examples: dict[Name, PredictionExample] = Field(description="Name -> example; one picture (and DVC stage) each. Comes with the profile.")


class SocialFigure(Section):
    """The social force of a fold's trained rho (stage `social_figure`): a meeting and a following case, and |F| against neighbour distance."""

    fold: Name = Field(description="ETH/UCY fold whose networks and test targets are drawn; its models must be trained (a key of `evaluations`).")
    model: Literal["stagewise", "full"] = Field(description="The fine-tuned full model (`pf`) or the stage-wise one before fine-tuning (`pf_stagewise`).")
    max_targets: int | None = Field(ge=1, description="Test targets through the model: all (null) or a sample of this many drawn with seed 0.")
    bin_m: float = Field(gt=0, description="Width of the distance bins of the |F| curves, meters.")
    max_distance_m: float = Field(gt=0, description="Where the curves' last distance bin ends, meters (a multiple of `bin_m`).")

    @model_validator(mode="after")
    def _whole_bins(self) -> SocialFigure:
        """`max_distance_m` is a whole number (at least 1) of `bin_m`."""
        bins = self.max_distance_m / self.bin_m
        if round(bins) < 1 or abs(bins - round(bins)) > 1e-9:
            raise ValueError(f"max_distance_m: {self.max_distance_m} is not a whole number of bin_m ({self.bin_m})")
        return self


class Figures(Section):
    """Pictures of the representation and of trained predictions."""

    fields: dict[Name, FieldFigure] = Field(min_length=1, description="Name -> example of the stage `figures` (docs/figures/fields/<name>.png).")
    predictions: Predictions
    social: SocialFigure


# --- evaluation ------------------------------------------------------------------------------------


class CvmS(Section):
    """CVM-S (Schoeller et al. 2020)."""

    heading_sigma_deg: float = Field(gt=0, description="Sample headings are rotated by N(0, sigma), degrees.")


class Benchmark(Section):
    """How one benchmark measures errors."""

    split: Name = Field(description="Split of the fold that is evaluated.")
    coordinates: Literal["xy", "uv"] = Field(description="`xy`: world meters; `uv`: pixels of the full-resolution reference image.")
    unit: Text = Field(description="Unit name of the reported errors.")


class EvalDataset(Section):
    """Per-dataset error scale and extra horizons."""

    pixel_scale: float = Field(default=1.0, gt=0, description="Factor on the errors (SDD paper protocol: pixels at 1/5 resolution).")
    horizons_s: list[Annotated[float, Field(gt=0)]] = Field(default=[], description="Horizons (seconds, within the prediction) of extra ADE/FDE columns.")


class Subsets(Section):
    """Interaction subsets of the test targets, from observed data only (a neighbour: another member of the window present at the last observed step, and for velocities the step before it)."""

    near_radius_m: float = Field(gt=0, description="`near_2m`: a neighbour within this distance of the target at the last observed step, meters.")
    approach_min_distance_m: float = Field(gt=0, description="`approaching`: the neighbour is at least this far away at the last observed step, meters.")
    closing_speed_mps: float = Field(ge=0, description="`approaching`: and closes in faster than this, -(r . v_rel) / |r|, meters per second.")
    approach_radius_m: float = Field(gt=0, description="`approaching`: and its constant-velocity path comes this close to the target's within the predicted horizon, meters.")


SamplerName = Literal["iid", "qmc", "mixture", "endpoint"]  # `potential_field.prediction.samplers.SAMPLERS` (a test keeps them equal)
SAMPLER_KEYS = {"iid": (), "qmc": (), "mixture": ("component_share", "heading_correlation"), "endpoint": ("candidates", "iterations", "representative")}


class Sampler(Section):
    """How the K samples are drawn from the fields (conf/sampler/, `potential_field.prediction.samplers`); each sampler takes its own keys only."""

    name: SamplerName = Field(description="The sampler: iid (one heading and one speed draw per sample), qmc (the same from scrambled Sobol points), mixture (a field per sample, AR(1) heading walk), endpoint (k-means reduction of many iid samples).")
    component_share: float | None = Field(default=None, ge=0, le=1, description="mixture: share of samples driven by O_X or O_I (split by chi's weight Y) instead of the fused O.")
    heading_correlation: float | None = Field(default=None, ge=0, le=1, description="mixture: rho of the heading noise's AR(1) walk over the steps (1: one constant angle).")
    candidates: int | None = Field(default=None, ge=1, description="endpoint: iid samples drawn before the reduction to K (at least eval.k_samples).")
    iterations: int | None = Field(default=None, ge=0, description="endpoint: Lloyd iterations of the k-means on the endpoints.")
    representative: Literal["medoid", "mean"] | None = Field(default=None, description="endpoint: a cluster's path: its member nearest the centre, or its members' mean path.")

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

    methods: list[Method] = Field(min_length=1, description="Methods to evaluate, each once.")
    k_samples: int = Field(ge=1, description="Best-of-K for minADE_K / minFDE_K, and the samples of the KDE NLL.")
    cvm_s: CvmS
    collision_radius_m: float = Field(gt=0, description="A predicted target collides when this close to another agent's true position, meters.")
    group_collision_radius_m: float = Field(gt=0, description="The same at a second radius, for people walking in groups (`collision_rate_group`), meters.")
    subsets: Subsets
    coverage_horizons_s: list[Annotated[float, Field(gt=0)]] = Field(min_length=1, description="Horizons (seconds) of the calibration shares coverage_50/coverage_90 (truths inside the samples' 50 %/90 % highest-density regions); the unsuffixed keys are the prediction's last step (4.8 s; 4 s on the SDD paper protocol), whatever the horizons.")
    batch_size: int = Field(ge=1, description="Targets per batch of the potential-field methods.")
    seed: Seed
    benchmarks: dict[Name, Benchmark] = Field(min_length=1, description="Benchmark name (of `evaluations.<fold>.benchmark`) -> how it measures errors.")
    datasets: dict[DatasetName, EvalDataset] = Field(description="Per dataset: error unit scale and horizons (seconds) of extra ADE/FDE columns.")

    @model_validator(mode="after")
    def _unique_methods(self) -> Eval:
        """`eval.methods` lists each method once."""
        if len(set(self.methods)) != len(self.methods):
            raise ValueError(f"methods: lists a method twice: {self.methods}")
        return self


# --- networks and training -------------------------------------------------------------------------


class UNetBlock(Section):
    """A U-Net; the patch sides must be divisible by stem_stride * 2**depth."""

    base_width: int = Field(ge=1, description="Channels of the first level (doubled per level).")
    depth: int = Field(ge=0, description="Down-sampling levels.")
    stem_stride: Literal[1, 2] = Field(description="2: run the U-Net at half resolution and upsample the head.")


class SocialModel(UNetBlock):
    """rho: social input channels (from the neighbours' observed states) -> G force maps."""

    inputs: list[SocialInput] = Field(min_length=1, description="Input channel families: field (B), mask (B's mask), velocity (neighbours' last observed velocities), occupancy (their constant-velocity positions at future_steps), own_velocity (the target's).")
    future_steps: list[Annotated[int, Field(ge=0)]] = Field(min_length=1, description="Steps ahead of the last observed one at which the occupancy channels draw the neighbours (0: where they are).")
    sigma_cells: float = Field(gt=0, description="Standard deviation of a neighbour's Gaussian splat, cells.")
    max_neighbours: int = Field(ge=1, description="Nearest neighbours within r stored per target (stage neighbours).")
    force_groups: int = Field(ge=1, description="Force maps over the predicted steps: step tau reads map floor(tau * G / T); 1 is one static force. At most windows.<dataset>.pred_len.")

    @model_validator(mode="after")
    def _unique_inputs(self) -> SocialModel:
        """`model.social.inputs` lists each family once."""
        if len(set(self.inputs)) != len(self.inputs):
            raise ValueError(f"inputs: lists a family twice: {self.inputs}")
        return self


class InertialModel(Section):
    """phi: observed past (agent frame) -> field of the full sample."""

    hidden: list[Annotated[int, Field(ge=1)]] = Field(description="Hidden layer widths of the MLP.")
    start_channels: int = Field(ge=1, description="Channels of the MLP's output grid.")
    n_up: int = Field(ge=0, description="Doublings to the patch grid; the patch sides must be divisible by 2**n_up.")
    min_width: int = Field(ge=1, description="Fewest channels of an up-sampling stage.")


class Chi(Section):
    """chi: fusion of the environment and inertial direction fields."""

    hidden: int = Field(ge=1, description="Hidden width.")
    n_hidden_layers: int = Field(ge=1, description="Hidden layers.")


class MotionModel(Section):
    """zeta_I, zeta_X: field -> unit direction + angle variance; chi: fusion."""

    zeta: UNetBlock
    chi: Chi


class SpeedModel(UNetBlock):
    """psi: inertial field -> mean and variance of the speed per future step."""

    pooled_size: int = Field(ge=1, description="Side of the pooled feature layout; at most the deepest map's side (patch / (stem_stride * 2**depth)).")
    hidden: list[Annotated[int, Field(ge=1)]] = Field(description="Hidden layer widths of the head.")
    relative_to_last_speed: bool = Field(description="mean = softplus(raw + softplus^-1(base speed)): raw 0 keeps that speed.")
    base_speed_steps: int = Field(ge=2, description="k: the base speed is the length of the least-squares velocity over the last k observed positions (2 = the last step).")
    features: list[ObservedFamily] = Field(description="Observed feature families (fields.observed) concatenated with the pooled features into the head; [] = none.")

    @model_validator(mode="after")
    def _unique_features(self) -> SpeedModel:
        """`model.speed.features` lists each family once."""
        if len(set(self.features)) != len(self.features):
            raise ValueError(f"features: lists a family twice: {self.features}")
        return self


class EnvModel(UNetBlock):
    """kappa: scene patch -> environment field."""

    input_norm: Literal["none", "instance"] = Field(default="none", description="instance: standardise each channel of each patch over its pixels before the U-Net (insensitive to a camera's brightness and contrast); none: the patch as stored.")


class Model(Section):
    """Network sizes (constructor arguments of potential_field.models), one block per network."""

    env: EnvModel
    inertial: InertialModel
    motion: MotionModel
    speed: SpeedModel
    social: SocialModel


class TrainCommon(Section):
    """Training settings of every network (a network's own block overrides them)."""

    seed: Seed
    batch_size: int = Field(ge=1, description="Samples per training step.")
    num_workers: int = Field(ge=0, description="DataLoader worker processes (0: in the training process).")
    torch_threads: int = Field(ge=1, description="torch intra-op threads.")
    lr: float = Field(gt=0, description="Adam learning rate.")
    weight_decay: float = Field(ge=0, description="Adam weight decay.")
    early_stopping_patience: int = Field(ge=0, description="Epochs without a better monitored validation number before stopping.")
    monitor: Literal["val/loss"] = Field(description="What selects the kept checkpoint (and stops early) where a network sets none.")
    nll_beta: float = Field(ge=0, le=1, description="beta-NLL exponent of the direction and speed losses (0: plain NLL).")
    log_every_n_steps: int = Field(ge=1, description="Training steps between logged values.")


class FieldTraining(Section):
    """A network trained on masked fields."""

    unvisited_weight: float = Field(ge=0, description="lambda on cells no trajectory visits.")


class EnvTraining(FieldTraining):
    """The environment network."""

    rotation_jitter_deg: float = Field(ge=0, le=180, description="Random patch rotation in training, degrees (test patches are not multiples of 45 degrees).")


class RolloutTraining(Section):
    """A network selected on a rolled-out ADE."""

    monitor: Literal["val/loss", "val/nll", "val/rollout_ade"] = Field(description="What selects the kept checkpoint (and stops early).")
    rollout_weight: float = Field(ge=0, description="Weight of the rollout ADE (cells) in the loss.")


class SocialTraining(Section):
    """The social network."""

    smoothness_weight: float = Field(ge=0, description="Weight of the force field's smoothness term.")
    monitor: Literal["val/loss", "val/fit", "val/rollout_ade"] = Field(description="What selects the kept checkpoint (and stops early).")
    fit_weight: float = Field(ge=0, description="Weight of the teacher-forced residual fit L_F in the loss.")
    rollout_weight: float = Field(ge=0, description="Weight of the full single prediction's rollout ADE (cells) in the loss.")


class FinetuneTraining(Section):
    """End-to-end fine-tuning (stage `finetune@<fold>`) of zeta_I, zeta_X, chi, psi and rho through the rollout."""

    lr: float = Field(gt=0, description="Adam learning rate (from the stage-wise weights).")
    monitor: Literal["val/loss", "val/ade_m", "val/fde_m", "val/ade_fde_m"] = Field(description="What selects the kept checkpoint (and stops early).")
    k_samples: int = Field(ge=1, description="Samples of the best-of-K term.")
    k_sample_weight: float = Field(ge=0, description="Weight of minADE_K (m) next to the single prediction's ADE + FDE (m).")
    stagewise_weight: float = Field(ge=0, description="Weight of the stage-wise losses (direction NLLs, speed NLL, force fit) kept as regularisers.")
    smoothness_weight: float = Field(ge=0, description="Weight of the force field's smoothness term in the force fit.")


class Ablation(Section):
    """The fine-tuned models to train (`dvc exp run -S ablation=inertial`): each variant a model of its own."""

    name: Name = Field(description="Name of the option (conf/ablation/).")
    variants: list[Variant] = Field(min_length=1, description="Variants: full (every network), inertial (zeta_X and psi: O = O_X, F = 0), no_social (all but rho).")

    @model_validator(mode="after")
    def _unique_variants(self) -> Ablation:
        """`ablation.variants` lists each variant once."""
        if len(set(self.variants)) != len(self.variants):
            raise ValueError(f"variants: lists a variant twice: {self.variants}")
        return self


class Budget(Section):
    """Training budget of one network."""

    max_epochs: int = Field(ge=1, description="Epochs.")
    train_samples_per_epoch: int = Field(ge=1, description="Training samples drawn per epoch (seeded).")
    val_samples: int = Field(ge=1, description="Validation samples, at least (or all): every s-th val target in stored order, s = max(1, n // val_samples).")
    early_stopping_patience: int | None = Field(default=None, ge=0, description="Epochs without a better monitored validation number before stopping (default: train.common's).")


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
    held_out_val: dict[DatasetName, list[Text]] = Field(description="Datasets without val files: training files held out for model selection.")
    env: EnvTraining
    inertial: FieldTraining
    motion: RolloutTraining
    speed: RolloutTraining
    social: SocialTraining
    finetune: FinetuneTraining
    budget: Budgets


class Trainer(Section):
    """Lightning Trainer arguments."""

    accelerator: Literal["cpu", "gpu", "cuda", "mps", "auto"] = Field(description="Device kind.")
    devices: int = Field(ge=1, description="Processes (devices) per node.")
    num_nodes: int = Field(ge=1, description="Nodes.")
    strategy: Literal["auto", "ddp", "ddp_spawn", "ddp_notebook", "ddp_find_unused_parameters_true", "fsdp", "single_device"] = Field(description="Lightning strategy.")
    precision: Literal["64-true", "32-true", "16-true", "bf16-true", "16-mixed", "bf16-mixed"] = Field(description="Lightning precision.")
    deterministic: bool = Field(description="Deterministic kernels (bitwise reproducible on CPU).")


class Predict(Section):
    """Limits of one `potential-field predict` call (its `--k` and the agents of its `--tracks` file), so that
    one call stays within bounded memory whatever it is given."""

    max_k: int = Field(ge=1, description="Largest accepted `--k`, samples per agent (the benchmarks use K = 20).")
    max_agents: int = Field(ge=1, description="Most distinct agent ids in the `--tracks` file.")


class Evaluation(Section):
    """One fold to train and evaluate."""

    benchmark: Name = Field(description="Benchmark (a key of `eval.benchmarks`) the fold reports under.")
    dataset: DatasetName = Field(description="Dataset (a key of `data`) whose split file defines the fold.")


class Transfer(Section):
    """One cross-dataset (zero-shot) evaluation: a trained fold's networks on another fold's test targets
    (stage `transfer@<pair>`). The four derived keys are interpolated from `evaluations` in conf/profile/."""

    train: Name = Field(description="Fold (a key of `evaluations`) whose trained networks predict.")
    test: Name = Field(description="Fold (a key of `evaluations`) whose evaluation split's targets they predict, under its benchmark's protocol.")
    train_benchmark: Name = Field(description="`evaluations.<train>.benchmark` (where the networks are: models/<benchmark>/<train>).")
    train_dataset: DatasetName = Field(description="`evaluations.<train>.dataset` (the networks' patch geometry and steps).")
    test_benchmark: Name = Field(description="`evaluations.<test>.benchmark` (how errors are measured).")
    test_dataset: DatasetName = Field(description="`evaluations.<test>.dataset` (whose windows, fields and patches are read).")


class TransferEval(Section):
    """Cross-dataset evaluation (stages `transfer`, `report`)."""

    methods: list[Method] = Field(min_length=1, description="Methods run on every pair (each once; the headline sampler only).")
    pairs: dict[Name, Transfer] = Field(description="Pair name (`<train>-to-<test>`) -> the two folds; one `transfer@<pair>` each. Comes with the profile.")


# --- the whole file --------------------------------------------------------------------------------


class Params(Section):
    """The composed ``params.yaml``."""

    data: Data
    datasets: list[DatasetName] = Field(description="The keys of `data` (composed: `${oc.dict.keys:data}`): the datasets of the per-dataset stages `ingest` ... `patches`.")
    windows: PerDataset[Windows]
    fields: PerDataset[Fields]
    patches: PerDataset[Patches]
    figures: Figures
    eval: Eval
    model: Model
    train: Train
    trainer: Trainer
    predict: Predict
    sampler: Sampler = Field(description="The headline sampler: method pf's samples (conf/sampler/; `dvc exp run -S sampler=qmc`).")
    samplers: dict[Name, Sampler] = Field(min_length=1, description="Samplers evaluated side by side on method pf's fields, reported as pf:<name>.")
    ablation: Ablation
    profile_name: Name = Field(description="Name of the profile (conf/profile/) the sample budgets come from.")
    evaluations: dict[Name, Evaluation] = Field(min_length=1, description="Fold -> benchmark and dataset; one `train@<fold>`, `finetune@<fold>` and `evaluate@<fold>` each.")
    transfer: TransferEval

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
    def _examples_exist(self) -> Params:
        """Each `figures.predictions.examples.<name>.fold` is a key of `evaluations`."""
        for name, example in self.figures.predictions.examples.items():
            if example.fold not in self.evaluations:
                raise ValueError(f"figures.predictions.examples.{name}.fold: {example.fold!r} is not a key of evaluations ({', '.join(self.evaluations)})")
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
        `model.speed.base_speed_steps` for every dataset in `evaluations`."""
        for dataset in self.data.names():
            steps, obs_len = getattr(self.fields, dataset).geometry.heading_steps, getattr(self.windows, dataset).obs_len
            if steps > obs_len:
                raise ValueError(f"fields.{dataset}.geometry.heading_steps: {steps} is above windows.{dataset}.obs_len ({obs_len})")
        for dataset in sorted({run.dataset for run in self.evaluations.values()}):
            steps, obs_len = self.model.speed.base_speed_steps, getattr(self.windows, dataset).obs_len
            if steps > obs_len:
                raise ValueError(f"model.speed.base_speed_steps: {steps} is above windows.{dataset}.obs_len ({obs_len})")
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
            if getattr(self.fields, train).geometry != getattr(self.fields, test).geometry:
                raise ValueError(f"transfer.pairs.{pair}: fields.{train}.geometry and fields.{test}.geometry differ (the networks read the test patches as they are)")
            train_windows, test_windows = getattr(self.windows, train), getattr(self.windows, test)
            if train_windows.obs_len != test_windows.obs_len:
                raise ValueError(f"transfer.pairs.{pair}: windows.{train}.obs_len ({train_windows.obs_len}) and windows.{test}.obs_len ({test_windows.obs_len}) differ")
            if train_windows.pred_len < test_windows.pred_len:
                raise ValueError(f"transfer.pairs.{pair}: the networks predict windows.{train}.pred_len = {train_windows.pred_len} steps, fewer than windows.{test}.pred_len = {test_windows.pred_len}")
        return self
