"""Hydra multirun (not a DVC stage): the ``train`` -> ``evaluate`` chain of one fold for each config override.

    python -m pipeline.train_sweep --multirun fold=zara1 train.common.lr=1e-3,3e-4 \\
        train_sweep.nets=[speed] train_sweep.methods=[pf_stagewise] hydra/launcher=submitit_slurm

The job's objective (what Hydra returns to an optimising sweeper) is the first method's validation
ADE; test scores are computed only with `report_test=true`, logged as `test/...`, never returned.
Reads data/ and the fold's models/ (run `dvc repro` first); each job writes only to its folder of
outputs/train_sweeps/ (git-ignored). Any launcher: joblib, submitit_local, submitit_slurm (docs/cluster.md).
"""

import warnings

import hydra
from omegaconf import DictConfig

from potential_field.evaluation.sweep import job_context
from potential_field.training_sweep import run_training_job

# conf/hydra/launcher/submitit_*.yaml are checked against the plugin's schemas of the same name on purpose.
warnings.filterwarnings("ignore", message=".*is validated against ConfigStore schema with the same name", category=UserWarning)


@hydra.main(version_base="1.3", config_path="../conf", config_name="train_sweep")
def main(cfg: DictConfig) -> float:
    params, output_dir, sweep_dir, overrides = job_context(cfg)
    results = run_training_job(
        params, cfg.fold, list(cfg.train_sweep.nets), list(cfg.train_sweep.methods), overrides, output_dir, sweep_dir,
        report_test=bool(cfg.report_test),
    )  # fmt: skip
    for method, values in results.items():
        print(f"{cfg.fold} {method} [{overrides}] validation: {values}")
    first = next(iter(results.values()), {})
    return float(first.get("ADE", float("nan")))


if __name__ == "__main__":
    main()
