"""Where a fold's single predictions lose their accuracy: direction or speed (validation files only).

Rolls out the fold's trained networks on a seeded sample of its validation targets and swaps in
oracle or constant-velocity parts, all in the agent frame and on the same targets:

    pf, pf_no_social, pf_inertial     the evaluation methods
    pf_dir + true_speed               the fused direction field, driven at the true speed of each step
    pf_dir + cvm_speed                ... at the last observed speed
    cvm_dir + pf_speed                along the last observed direction at the predicted speeds
    cvm_dir + true_speed              ... at the true speeds (how far a straight line can go)

and the angle between each direction field, read at the true step starts, and the true step
direction (first step, and all steps). Model selection and design choices are judged on these
validation numbers, never on a test scene.

    .venv/bin/python benchmarks/diagnose_rollout.py [--fold zara1] [--targets 2048]
"""

import argparse
from pathlib import Path

import torch
from torch.utils.data import DataLoader

from potential_field.config import read_params
from potential_field.evaluation.evaluate import model_context
from potential_field.geometry.frames import geometry_of
from potential_field.models.motion import signed_angle
from potential_field.models.sampling import read_at
from potential_field.prediction.rollout import Fields, rollout
from potential_field.samples.datasets import model_inputs
from potential_field.samples.folds import fold_files


def straight(start: torch.Tensor, direction: torch.Tensor, speeds: torch.Tensor) -> torch.Tensor:
    """Positions (N, T, 2) along a fixed unit direction (N, 2) at per-step speeds (N, T)."""
    return start[:, None] + direction[:, None] * speeds.cumsum(dim=1)[..., None]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fold", default="zara1")
    parser.add_argument("--targets", type=int, default=2048)
    parser.add_argument("--model", default="full", help="stagewise, or a fine-tuned variant (full, inertial, no_social)")
    args = parser.parse_args()
    params = read_params(Path("params.yaml"))
    run = params["evaluations"][args.fold]
    dataset, benchmark = run["dataset"], run["benchmark"]
    geometry = geometry_of(params["fields"][dataset])
    torch.set_num_threads(int(params["train"]["common"]["torch_threads"]))
    held_out = params["train"]["held_out_val"].get(dataset, [])
    val_files = fold_files(Path(f"data/trajectories/{dataset}_splits.json"), args.fold, held_out)["val"]
    context = model_context(Path(f"models/{benchmark}/{args.fold}"), Path(f"data/fields/{dataset}"), Path(f"data/patches/{dataset}"),
                            Path(f"data/neighbours/{dataset}"), val_files, params, dataset, max_targets=args.targets, models=(args.model,))  # fmt: skip
    networks, data = context.networks[args.model], context.dataset

    errors: dict[str, list[torch.Tensor]] = {}
    angles: dict[str, list[torch.Tensor]] = {}
    with torch.inference_mode():
        for batch in DataLoader(data, batch_size=256, collate_fn=lambda b: b):
            b = model_inputs(batch)
            full = networks.fields(b, environment=True, social=True)
            no_social = networks.fields(b, environment=True, social=False)
            inertial = networks.fields(b, environment=False, social=False)
            past, truth = b["past_cells"], b["future_cells"]
            start, velocity = past[:, -1], past[:, -1] - past[:, -2]
            true_speed = b["step_speed_cells"]
            cvm_speed = velocity.norm(dim=1, keepdim=True).expand_as(true_speed).contiguous()
            cvm_dir = velocity / velocity.norm(dim=1, keepdim=True).clamp_min(1e-9)
            with_speed = lambda speed: Fields(no_social.direction, no_social.angle_var, speed, no_social.speed_var)  # noqa: E731
            predictions = {
                "cvm": straight(start, cvm_dir, cvm_speed),
                "pf": rollout(full, start),
                "pf_no_social": rollout(no_social, start),
                "pf_inertial": rollout(inertial, start),
                "pf_dir + true_speed": rollout(with_speed(true_speed), start),
                "pf_dir + cvm_speed": rollout(with_speed(cvm_speed), start),
                "cvm_dir + pf_speed": straight(start, cvm_dir, full.speed_mean),
                "cvm_dir + true_speed": straight(start, cvm_dir, true_speed),
            }
            for name, cells in predictions.items():
                distance = (cells - truth).norm(dim=-1) * geometry.metres_per_cell
                errors.setdefault(name, []).append(torch.stack([distance.mean(dim=1), distance[:, -1]], dim=1))
            moving, true_dir = b["step_moving"], b["step_direction"]
            fields = {"fused O": no_social.direction, "inertial O_X": inertial.direction, "cvm": None}
            for name, field in fields.items():
                read = cvm_dir[:, None].expand_as(true_dir) if field is None else read_at(field, b["step_start_cells"])
                angle = signed_angle(read, true_dir).abs().rad2deg()
                angles.setdefault(f"{name}, first step", []).append(angle[:, 0][moving[:, 0]])
                angles.setdefault(f"{name}, all steps", []).append(angle[moving])

    print(f"fold {args.fold}: a seeded sample of {len(data)} validation targets in {', '.join(val_files)}")
    print(f"{'single prediction':24s} {'ADE (m)':>8s} {'FDE (m)':>8s}")
    for name, parts in errors.items():
        ade, fde = torch.cat(parts).mean(dim=0).tolist()
        print(f"{name:24s} {ade:8.3f} {fde:8.3f}")
    print(f"{'direction error (deg)':24s} {'mean':>8s} {'median':>8s}")
    for name, parts in angles.items():
        values = torch.cat(parts)
        print(f"{name:24s} {values.mean().item():8.2f} {values.median().item():8.2f}")


if __name__ == "__main__":
    main()
