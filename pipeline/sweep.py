"""Hydra multirun (not a DVC stage): evaluation-time switches on the DVC-trained, fine-tuned networks.

    python -m pipeline.sweep --multirun switch=inertial,no_social,full \\
        fold=eth,hotel,univ,zara1,zara2 hydra/launcher=joblib hydra.launcher.n_jobs=2

The job's objective is the validation ADE; test scores only with `report_test=true` (as `test/...`).
Reads models/ and data/ (run `dvc repro` first); writes only to outputs/sweeps/ (git-ignored).
Any launcher: joblib, submitit_local, submitit_slurm (docs/cluster.md).
"""

import warnings

import hydra
from omegaconf import DictConfig

from potential_field.evaluation.sweep import job_context, run_ablation_job

# conf/hydra/launcher/submitit_*.yaml are checked against the plugin's schemas of the same name on purpose.
warnings.filterwarnings("ignore", message=".*is validated against ConfigStore schema with the same name", category=UserWarning)


@hydra.main(version_base="1.3", config_path="../conf", config_name="sweep")
def main(cfg: DictConfig) -> float:
    params, output_dir, sweep_dir, _ = job_context(cfg)
    results = run_ablation_job(params, cfg.fold, cfg.switch.method, output_dir, sweep_dir, report_test=bool(cfg.report_test))
    print(f"{cfg.fold} {cfg.switch.name} validation: {results}")
    return float(results.get("ADE", float("nan")))


if __name__ == "__main__":
    main()
