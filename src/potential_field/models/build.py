"""Networks from their config blocks (``model.<net>``) and from training checkpoints."""

from __future__ import annotations

import pickle
import pickletools
import re
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from torch import nn

from potential_field.errors import InputError
from potential_field.models.environment import EnvironmentNet
from potential_field.models.inertial import InertialNet
from potential_field.models.modes import ModesNet
from potential_field.models.motion import FusionNet, MotionNet
from potential_field.models.social import SocialNet
from potential_field.models.speed import SpeedNet
from potential_field.paths import CHECKPOINT, stage_file, stage_file_error

NETWORKS = ("env", "inertial", "motion", "speed", "social")
MODES = "modes"  # μ, the learned modes: trained by fine-tuning only (model.modes.count > 0), never stage-wise
FINETUNE = "finetune"  # the provenance record's network of a fine-tuned model's checkpoint (it holds them all)
# A checkpoint's provenance record (training.run.export_checkpoint): whose networks it holds. training_data
# is the SHA-256 of the trajectory rows of the fold's train and val files (training.run.training_data_hash).
PROVENANCE_KEYS = ("benchmark", "dataset", "fold", "net", "variant", "training_data")
Owner = tuple[str, str]  # (benchmark, fold) of a fold's networks
# Each network is trained on the outputs of these frozen, already trained networks (DESIGN §4).
UPSTREAM: dict[str, tuple[str, ...]] = {
    "env": (),
    "inertial": (),
    "motion": ("env", "inertial"),
    "speed": ("inertial",),
    "social": ("env", "inertial", "motion", "speed"),
}


def _kwargs(cfg: Mapping[str, Any]) -> dict[str, Any]:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in cfg.items()}


def build_network(name: str, model_cfg: Mapping[str, Any], geometry_hw: tuple[int, int], obs_len: int, pred_len: int) -> nn.Module:
    """A fresh network ``name`` of ``NETWORKS`` or ``MODES`` (motion is the module dict of zeta_I, zeta_X and chi)."""
    cfg = model_cfg[name]
    if name == "env":
        return EnvironmentNet(**_kwargs(cfg))
    if name == "inertial":
        return InertialNet(obs_len=obs_len, height=geometry_hw[0], width=geometry_hw[1], **_kwargs(cfg))
    if name == "motion":
        return nn.ModuleDict(
            {
                "zeta_i": MotionNet(**_kwargs(cfg["zeta"])),
                "zeta_x": MotionNet(**_kwargs(cfg["zeta"])),
                "chi": FusionNet(**_kwargs(cfg["chi"])),
            }
        )
    if name == "speed":
        return SpeedNet(pred_len=pred_len, obs_len=obs_len, grid_hw=geometry_hw, **_kwargs(cfg))
    if name == "social":  # max_neighbours sizes the stored states (stage neighbours), not the network
        return SocialNet(pred_len=pred_len, **{k: v for k, v in _kwargs(cfg).items() if k != "max_neighbours"})
    if name == MODES:
        return ModesNet(obs_len=obs_len, **_kwargs(cfg))
    raise InputError("--net", f"unknown network {name!r} (known: {', '.join(NETWORKS)})")


def read_checkpoint(path: Path, missing: str = "is missing") -> dict[str, Any]:
    """The checkpoint at ``path``, read weights-only (``torch.load(weights_only=True)``: tensors and plain
    containers, so no pickled code ever runs), holding a ``state_dict`` of tensors. A missing, foreign
    (a bare pickle, another zip), truncated or damaged file, or one without weights, is one error naming
    it and the stage that writes it (`potential_field.paths.stage_file_error`)."""
    stage_file(path, CHECKPOINT, missing)
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # a damaged archive or pickle fails in any of the unpickler's ways (EOFError, IndexError, struct.error, ...)
        if cut := _pickle_cut_short(path):
            raise stage_file_error(path, f"damaged checkpoint (its {cut} is cut short)") from None
        if isinstance(exc, pickle.UnpicklingError):  # an object that is not weights: torch refuses it before it is built
            found = re.search(r"Unsupported global: GLOBAL (\S+)", str(exc))
            raise stage_file_error(path, f"holds pickled objects other than weights ({found.group(1) if found else 'not a tensor'}), "
                                   "refused: checkpoints are read weights-only") from None  # fmt: skip
        reason = re.sub(r"^\[enforce fail at [^\]]*\]\s*\.?\s*", "", str(exc)).split(". ")[0]  # torch's first sentence
        raise stage_file_error(path, f"damaged checkpoint ({reason or type(exc).__name__})") from None
    state = checkpoint.get("state_dict") if isinstance(checkpoint, dict) else None
    if not isinstance(state, dict) or not all(isinstance(value, torch.Tensor) for value in state.values()):
        raise stage_file_error(path, "holds no state_dict of weights (not a checkpoint of the training stages)")
    return checkpoint


def _pickle_cut_short(path: Path) -> str | None:
    """The name of the pickle inside the checkpoint archive at ``path`` (``<archive>/data.pkl``) when it
    ends before its STOP opcode (an interrupted write of the archive's member); None for an archive that
    cannot be read as a zip, or whose pickle is whole. Only parses the opcodes: nothing is unpickled."""
    try:
        with zipfile.ZipFile(path) as archive:
            name = next((member for member in archive.namelist() if member.endswith("/data.pkl")), None)
            data = archive.read(name) if name is not None else None
    except (zipfile.BadZipFile, OSError, EOFError):
        return None
    if data is None:
        return None
    try:
        for _ in pickletools.genops(data):
            pass
    except ValueError:  # "pickle exhausted before seeing STOP", an opcode's argument cut off
        return name.rsplit("/", 1)[-1]
    return None


def check_trained_for(
    path: Path, checkpoint: Mapping[str, Any], geometry_hw: tuple[int, int], obs_len: int, pred_len: int, variant: str | None = None,
) -> None:  # fmt: skip
    """The patch and steps a checkpoint's networks were trained for (its ``hyper_parameters``) are the ones
    asked for, and a fine-tuned one is of ``variant``: a checkpoint of another dataset's geometry or
    windows, of an older config, or of another fine-tuned variant copied into place is refused."""
    hyper = checkpoint.get("hyper_parameters")
    wanted = {"geometry_hw": tuple(geometry_hw), "obs_len": obs_len, "pred_len": pred_len}
    if not isinstance(hyper, Mapping) or (lacking := [key for key in wanted if key not in hyper]):
        what = "holds no hyper_parameters" if not isinstance(hyper, Mapping) else f"its hyper_parameters lack {', '.join(lacking)}"
        raise stage_file_error(path, f"{what} (the {', '.join(wanted)} its networks were trained for): not a checkpoint of the training stages")
    found = {key: tuple(hyper[key]) if isinstance(hyper[key], (list, tuple)) else hyper[key] for key in wanted}
    if differ := [f"{key} {found[key]} where this run has {wanted[key]}" for key in found if found[key] != wanted[key]]:
        raise stage_file_error(path, f"was trained for {'; '.join(differ)}: a checkpoint of another dataset or of an older config")
    if variant is not None and hyper.get("variant") != variant:
        held = "no fine-tuned model" if hyper.get("variant") is None else f"the fine-tuned {hyper['variant']!r} model"
        raise stage_file_error(path, f"holds {held}, not the fine-tuned {variant!r} model")


def provenance_of(path: Path, checkpoint: Mapping[str, Any]) -> dict[str, str]:
    """The checkpoint's provenance record (``PROVENANCE_KEYS``, all strings), else an error naming the file:
    a checkpoint written before the training stages recorded whose networks it holds."""
    record = checkpoint.get("provenance")
    if not isinstance(record, Mapping) or not all(isinstance(record.get(key), str) for key in PROVENANCE_KEYS):
        raise stage_file_error(path, "holds no provenance record (benchmark, fold, network, training data): written by an older "
                               "version of the training stages, retrain the fold")  # fmt: skip
    return {key: record[key] for key in PROVENANCE_KEYS}


def checkpoint_owner(path: Path) -> Owner:
    """The (benchmark, fold) whose networks the checkpoint at ``path`` holds (its provenance record)."""
    record = provenance_of(path, read_checkpoint(path))
    return record["benchmark"], record["fold"]


def check_provenance(path: Path, checkpoint: Mapping[str, Any], net: str, owner: Owner | None) -> None:
    """The checkpoint holds ``net`` (``FINETUNE``: a fine-tuned model) of ``owner``'s fold (None: any fold):
    another network's or another fold's checkpoint copied into place is refused, saying whose it is."""
    record = provenance_of(path, checkpoint)
    whose = f"the {record['net']} checkpoint of {record['benchmark']} fold {record['fold']!r}" + (f" ({record['variant']})" if record["variant"] else "")
    if record["net"] != net:
        raise stage_file_error(path, f"is {whose}, not a {net} checkpoint: another network's checkpoint copied into place")
    if owner is not None and (record["benchmark"], record["fold"]) != tuple(owner):
        raise stage_file_error(path, f"is {whose} (trained on data {record['training_data'][:12]}), not of {owner[0]} fold {owner[1]!r}: "
                               "another fold's checkpoint copied into place")  # fmt: skip


def check_weights_fit(path: Path, network: nn.Module, weights: Mapping[str, torch.Tensor], name: str) -> None:
    """``weights`` are exactly ``network``'s (names and shapes), else an error: another network's checkpoint."""
    expected = network.state_dict()
    missing = [key for key in expected if key not in weights]
    unexpected = [key for key in weights if key not in expected]
    reshaped = [key for key in expected if key in weights and weights[key].shape != expected[key].shape]
    if missing or unexpected or reshaped:
        first = (missing or unexpected or reshaped)[0]
        raise stage_file_error(path, f"does not hold the {name} network's weights ({len(missing)} missing, {len(unexpected)} unexpected, "
                               f"{len(reshaped)} of another shape; first: {first}): another network's checkpoint")  # fmt: skip


def load_network(
    path: Path, name: str, model_cfg: Mapping[str, Any], geometry_hw: tuple[int, int], obs_len: int, pred_len: int,
    prefix: str = "net.", required: bool = True, variant: str | None = None, owner: Owner | None = None,
) -> nn.Module | None:  # fmt: skip
    """The trained network ``name`` from a Lightning checkpoint (its weights named ``<prefix>*``), in
    eval mode, every part of the checkpoint checked first (`read_checkpoint`, `check_provenance`,
    `check_trained_for`, `check_weights_fit`, every weight finite: a damaged file that still loads would
    make every prediction NaN, with exit code 0). ``required=False``: None when the checkpoint holds no such
    weights (a fine-tuned variant that did not tune ``name``); ``variant``: the fine-tuned variant the
    checkpoint must be; ``owner``: the (benchmark, fold) it must be of (None: any)."""
    checkpoint = read_checkpoint(path, f"checkpoint of the {name} network is missing" if variant is None else
                                 f"checkpoint of the fine-tuned {variant!r} model is missing")  # fmt: skip
    check_provenance(path, checkpoint, name if variant is None else FINETUNE, owner)
    check_trained_for(path, checkpoint, geometry_hw, obs_len, pred_len, variant)
    weights = {k.removeprefix(prefix): v for k, v in checkpoint["state_dict"].items() if k.startswith(prefix)}
    if not weights and not required:
        return None
    network = build_network(name, model_cfg, geometry_hw, obs_len, pred_len)
    check_weights_fit(path, network, weights, name)
    if bad := sum(int((~torch.isfinite(value)).sum()) for value in weights.values() if value.is_floating_point()):
        raise stage_file_error(path, f"the {name} network holds {bad} NaN or infinite weights: a damaged checkpoint")
    network.load_state_dict(weights)
    return network.eval()
