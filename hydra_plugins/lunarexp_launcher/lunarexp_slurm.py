"""``hydra/launcher=lunarexp_slurm``: submitit's SLURM launcher (same settings as
``submitit_slurm``), except that each soft job is submitted with a SLURM dependency on
the job that trains its rigid twin (:mod:`lunarexp.sweep_twins`).

The jobs that wait for nobody go out as one job array, as with ``submitit_slurm``; each
soft job that waits is its own ``sbatch --dependency=afterany:<twin's job>``. SLURM keeps
it pending, holding no node, until that job has ended. ``afterany`` rather than
``afterok``: when the twin's job fails or is cancelled, the soft job still runs, and
resumes or trains the twin itself, instead of staying pending forever.
"""

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, filter_overrides
from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf, SlurmQueueConf
from hydra_plugins.hydra_submitit_launcher.submitit_launcher import SlurmLauncher
from omegaconf import OmegaConf, open_dict

log = logging.getLogger(__name__)


@dataclass
class TwinOrderedSlurmConf(SlurmQueueConf):
    _target_: str = "hydra_plugins.lunarexp_launcher.lunarexp_slurm.TwinOrderedSlurmLauncher"


ConfigStore.instance().store(
    group="hydra/launcher", name="lunarexp_slurm", node=TwinOrderedSlurmConf(), provider="lunarexp"
)


class TwinOrderedSlurmLauncher(SlurmLauncher):
    """SlurmLauncher whose soft jobs depend on their rigid twin's job (module docstring)."""

    def launch(
        self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int
    ) -> Sequence[JobReturn]:
        import submitit

        from lunarexp.sweep_twins import twin_dependencies

        assert self.config is not None and len(job_overrides) > 0
        executor = submitit.AutoExecutor(
            cluster="slurm",
            folder=self.params["submitit_folder"],
            slurm_max_num_timeout=self.params["max_num_timeout"],
        )
        base_keys = set(OmegaConf.structured(BaseQueueConf).keys())
        skip = {"submitit_folder", "max_num_timeout"}
        params = {
            k if k in base_keys else f"slurm_{k}": v
            for k, v in self.params.items()
            if k not in skip
        }
        executor.update_parameters(**params)
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        log.info(f"Submitit 'slurm' sweep output dir : {sweep_dir}")

        job_params: list[tuple[Any, ...]] = []
        for idx, overrides in enumerate(job_overrides, start=initial_job_idx):
            log.info(f"\t#{idx} : {' '.join(filter_overrides(overrides))}")
            job_params.append(
                (
                    list(overrides),
                    "hydra.sweep.dir",
                    idx,
                    f"job_id_for_{idx}",
                    Singleton.get_state(),
                )
            )
        deps = twin_dependencies([self._twin_key(o) for o in job_overrides])

        jobs: dict[int, Any] = {}
        free = [i for i in range(len(job_params)) if i not in deps]
        if free:
            array = executor.map_array(self, *zip(*(job_params[i] for i in free), strict=True))
            jobs.update(zip(free, array, strict=True))
        extra = dict(params.get("slurm_additional_parameters") or {})
        for i, owner in sorted(deps.items()):
            executor.update_parameters(
                slurm_additional_parameters={
                    **extra,
                    "dependency": f"afterany:{jobs[owner].job_id}",
                }
            )
            jobs[i] = executor.submit(self, *job_params[i])
            log.info(
                f"\t#{initial_job_idx + i} waits in the queue for job "
                f"{jobs[owner].job_id} (#{initial_job_idx + owner}, its rigid twin)"
            )
        # Every job has ended before any failure is raised: the sweep returns once, whole.
        for job in jobs.values():
            job.wait()
        return [jobs[i].results()[0] for i in range(len(job_params))]

    def _twin_key(self, overrides: Sequence[str]) -> tuple[str, str | None]:
        """The job's (config hash, twin's hash); a config that does not compose waits for
        nobody (its job reports the error itself)."""
        from lunarexp.config import finalize
        from lunarexp.sweep_twins import twin_key

        assert self.hydra_context is not None and self.config is not None
        try:
            cfg = self.hydra_context.config_loader.load_sweep_config(self.config, list(overrides))
            with open_dict(cfg):  # Hydra's node is resolved only in the job itself
                del cfg["hydra"]
            return twin_key(finalize(cfg))
        except Exception as exc:  # noqa: BLE001 (reported by the job that runs it)
            log.warning(f"cannot compose {' '.join(overrides)} ({exc}); it waits for nobody")
            return (f"uncomposed:{id(overrides)}", None)
