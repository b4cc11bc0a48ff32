"""The validation side of the transfer pairs: trained networks on recordings of another camera that no
fold tests on.

    .venv/bin/python benchmarks/transfer_validation.py [--trained trajnet eth]

The SDD TrajNet networks on the ETH/UCY recordings that are no fold's test file (``crowds_zara03`` and
``uni_examples``, their train and val slices), and the eth fold's networks on SDD raw's validation
videos (held out of its training videos, never a test video): ``cvm``, ``cvm_s`` and the
potential-field models, through ``evaluate_split`` exactly as stage ``transfer`` runs them on the test
targets. It reads the committed data and models through a scratch folder holding split files that name
those recordings as the test split, and prints one JSON line per pair. Validation only: this is what a
transfer change would be chosen on (docs/experiments.md).

--colour-match tries a test-time remedy for κ on an unseen camera without retraining: every scene patch
of the test dataset is mapped, per recording and per RGB channel, to the mean and standard deviation of
the training dataset's patches (``x' = (x - mean_test) / std_test * std_train + mean_train``, clipped to
uint8). It reads only the test images, never their trajectories.

--speed observed and --direction straight are diagnostics, not remedies; they tell whether the directions
or the speeds fail to transfer. --speed observed replaces the speed network ψ's mean speed of every future
step by its base speed (the last observed step's length with ``model.speed.base_speed_steps: 2``,
constant velocity's speed), its variance kept. --direction straight replaces the direction field O by
+u everywhere, the agent frame's axis along the last observed step (constant velocity's heading). With
both, pf_inertial (no force) is constant velocity: its numbers must equal cvm's.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
from pathlib import Path

import numpy as np
import torch

from potential_field.config import load_params
from potential_field.evaluation.evaluate import evaluate_split, reported_split
from potential_field.fields.store import source_key
from potential_field.models.speed import SpeedDistribution, SpeedNet, base_speed
from potential_field.prediction.predictor import FoldNetworks

KEYS = ("ADE", "FDE", "minADE_20", "minFDE_20", "targets")
NEVER_TESTED = ("crowds_zara03", "uni_examples")  # ETH/UCY recordings only in train/val splits


def validation_root(data: Path, scratch: Path, linked_patches: bool = True) -> Path:
    """A data root whose split files name the validation recordings as each pair's test split."""
    for part in ("windows", "fields", "neighbours", *(["patches"] if linked_patches else [])):
        (scratch / part).symlink_to((data / part).resolve())
    (scratch / "trajectories").mkdir()
    eth = json.loads((data / "trajectories" / "eth_ucy_splits.json").read_text())
    files = sorted({f for fold in eth.values() for split in fold.values() for f in split})
    folds = {f"val_{name}": {"test": [f for f in files if f.startswith(name)]} for name in NEVER_TESTED}
    (scratch / "trajectories" / "eth_ucy_splits.json").write_text(json.dumps(folds))
    sdd = json.loads((data / "trajectories" / "sdd_raw_splits.json").read_text())
    (scratch / "trajectories" / "sdd_raw_splits.json").write_text(json.dumps({"paper": {"test": sdd["paper"]["val"]}}))
    return scratch


def channel_stats(images: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per-channel mean and standard deviation over ``images`` (each (N, H, W, 3) uint8)."""
    total, squares, count = np.zeros(3), np.zeros(3), 0
    for image in images:
        pixels = image.reshape(-1, 3).astype(np.float64)
        total, squares, count = total + pixels.sum(0), squares + (pixels**2).sum(0), count + len(pixels)
    mean = total / count
    return mean, np.sqrt(squares / count - mean**2)


def colour_matched(data: Path, scratch: Path, test_dataset: str, train_dataset: str, train_fold: str) -> None:
    """``scratch/patches/<test_dataset>``: the test dataset's patches, each recording's mapped to the
    per-channel mean and deviation of the patches of ``train_fold``'s train split (its networks' training files)."""
    source = data / "patches" / test_dataset
    target = scratch / "patches" / test_dataset
    (target / "targets").mkdir(parents=True)
    for entry in source.iterdir():
        if entry.name != "targets":
            (target / entry.name).symlink_to(entry.resolve())
    train_files = json.loads((data / "trajectories" / f"{train_dataset}_splits.json").read_text())[train_fold]["train"]
    shards = data / "patches" / train_dataset / "targets"
    mean_train, std_train = channel_stats([np.load(shards / source_key(name) / "image.npy", mmap_mode="r") for name in train_files])
    for shard in sorted((source / "targets").iterdir()):
        (target / "targets" / shard.name).mkdir()
        for entry in shard.iterdir():
            if entry.name != "image.npy":
                (target / "targets" / shard.name / entry.name).symlink_to(entry.resolve())
        image = np.load(shard / "image.npy")
        mean, std = channel_stats([image])
        mapped = (image.astype(np.float32) - mean) / np.maximum(std, 1e-6) * std_train + mean_train
        np.save(target / "targets" / shard.name / "image.npy", np.clip(np.rint(mapped), 0, 255).astype(np.uint8))


def observed_speed_forward(forward):
    """``SpeedNet.forward`` with the mean of every step replaced by the base speed (see --speed)."""

    def forward_with_base_speed(self: SpeedNet, field, past_cr, observed=None) -> SpeedDistribution:
        speed = forward(self, field, past_cr, observed)
        base = base_speed(past_cr, self.base_weights).to(speed.mean.dtype)
        return SpeedDistribution(base[:, None].expand_as(speed.mean), speed.var)

    return forward_with_base_speed


def straight_assemble(assemble):
    """``FoldNetworks._assemble`` with the direction field O replaced by +u (see --direction)."""

    def assemble_straight(parts, environment: bool, social: bool):
        fields = assemble(parts, environment, social)
        straight = torch.zeros_like(fields.direction)
        straight[:, 0] = 1.0
        return dataclasses.replace(fields, direction=straight)

    return staticmethod(assemble_straight)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--methods", nargs="+", default=["cvm", "cvm_s", "pf", "pf_inertial", "pf_no_social", "pf_stagewise"])
    parser.add_argument("--trained", nargs="+", choices=["trajnet", "eth"], default=["trajnet", "eth"],
                        help="whose networks: trajnet on the ETH/UCY recordings, eth on SDD raw's validation videos")
    parser.add_argument("--colour-match", action="store_true", help="map the test patches' colours to the training patches' (see above)")
    parser.add_argument("--speed", choices=["model", "observed"], default="model",
                        help="observed: every step's mean speed is the base speed (a diagnostic, see above)")
    parser.add_argument("--direction", choices=["model", "straight"], default="model",
                        help="straight: the direction field is +u everywhere (a diagnostic, see above)")
    args = parser.parse_args()
    params = load_params()
    if args.speed == "observed":
        SpeedNet.forward = observed_speed_forward(SpeedNet.forward)
    if args.direction == "straight":
        FoldNetworks._assemble = straight_assemble(FoldNetworks._assemble)
    pairs = [("trajnet", "sdd", "sdd_trajnet", f"val_{name}", "eth_ucy", "eth_ucy") for name in NEVER_TESTED]
    pairs.append(("eth", "eth_ucy", "eth_ucy", "paper", "sdd", "sdd_raw"))
    pairs = [pair for pair in pairs if pair[0] in args.trained]
    with tempfile.TemporaryDirectory() as tmp:
        root = validation_root(Path("data"), Path(tmp), linked_patches=not args.colour_match)
        if args.colour_match:
            (root / "patches").mkdir()
            for train, test_dataset, train_dataset in (("trajnet", "eth_ucy", "sdd_trajnet"), ("eth", "sdd_raw", "eth_ucy")):
                if train in args.trained:
                    colour_matched(Path("data"), root, test_dataset, train_dataset, train)
        for train, train_benchmark, train_dataset, test, benchmark, dataset in pairs:
            results = evaluate_split(benchmark=benchmark, fold=test, dataset=dataset, split=reported_split(params, benchmark), params=params, data_root=root,
                                     models_dir=Path("models") / train_benchmark / train, model_dataset=train_dataset,
                                     methods=args.methods, samplers={})  # fmt: skip
            scores = {method: {k: round(v, 4) for k, v in values.items() if k in KEYS} for method, values in results.items()}
            print(json.dumps({"pair": f"{train}-to-{test}", **scores}), flush=True)


if __name__ == "__main__":
    main()
