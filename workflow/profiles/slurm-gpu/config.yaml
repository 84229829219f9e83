__use_yte__: true
# GPU overlay for the SLURM profile: stack it AFTER workflow/profiles/slurm and ask the
# training runs for CUDA through the workflow config:
#
#   snakemake --profile workflow/profiles/slurm --profile workflow/profiles/slurm-gpu \
#             --config scale=quick device=cuda
#
# A later --profile replaces whole top-level keys of the earlier one, so this file repeats the
# base profile's default-resources and adds the GPU request (sbatch --gres). All other keys
# (executor, jobs, retries, ...) come from workflow/profiles/slurm. Only training jobs go to
# SLURM (every other rule is local), so only they get a GPU.
#   TD3_SLURM_GRES           the GRES string (default gpu:1; e.g. gpu:a100:1 on typed sites)
#   TD3_SLURM_GPU_PARTITION  partition of the GPU nodes (unset: TD3_SLURM_PARTITION / default)
__definitions__:
  - import os

default-resources:
  runtime: 30
  mem_mb: 2000
  cpus_per_task: 1
  gres: ?os.environ.get("TD3_SLURM_GRES", "gpu:1")
  ?if os.environ.get("TD3_SLURM_ACCOUNT"):
    slurm_account: ?os.environ["TD3_SLURM_ACCOUNT"]
  ?if os.environ.get("TD3_SLURM_GPU_PARTITION") or os.environ.get("TD3_SLURM_PARTITION"):
    slurm_partition: ?os.environ.get("TD3_SLURM_GPU_PARTITION") or os.environ["TD3_SLURM_PARTITION"]
