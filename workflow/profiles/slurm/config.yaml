__use_yte__: true
# SLURM profile (Snakemake 9 + snakemake-executor-plugin-slurm 2.8, pinned in environment.lock).
#
#   snakemake --profile workflow/profiles/slurm --config scale=quick
#
# Site specifics: set the environment variables below, or replace the ?os.environ... lines by
# literal values for your site. Do NOT pass `--default-resources ...` or `--set-resources ...`
# on the command line to change one entry: a command-line key replaces the profile's whole key
# (all runtime/memory defaults below would be lost).
#   TD3_SLURM_ACCOUNT    sbatch -A  (unset: the plugin guesses from your sacct history, else none)
#   TD3_SLURM_PARTITION  sbatch -p  (unset: the cluster's default partition)
#   TD3_SLURM_JOBS       jobs queued/running at once (default 100)
# GPU nodes: add the overlay profile, see workflow/profiles/slurm-gpu/config.yaml.
# More: workflow/slurm/README.md.
#
# The default workflow profile (workflow/profiles/default) is applied on top of this one and
# wins per key (cores, rerun-incomplete, keep-going, ...): keep cluster settings
# out of it.
__definitions__:
  - import os

executor: slurm
# jobs in the SLURM queue at once (one per training group); the local rules use --cores
jobs: ?int(os.environ.get("TD3_SLURM_JOBS", "100"))
# shared file systems may show a job's outputs on the submit host late
latency-wait: 60
# a failed or preempted/killed training job is resubmitted once; it resumes from its
# checkpoint (never a declared output, so snakemake leaves it in place)
retries: 1
# Job states: the plugin polls the states of all jobs of this run at once, by job name (the
# run's uuid), first this many seconds after a submission (plugin default 40), then ever less
# often (+10 s per poll without news, at most 180 s).
slurm-init-seconds-before-status-checks: 20
# ... with squeue, not sacct: plugin 2.8.0 does not recognise sacct's "CANCELLED by <uid>" (a
# job killed with scancel) as failed and would wait for it forever; squeue says "CANCELLED".
# Where squeue forgets finished jobs too soon (MinJobAge < 3 x the interval above) the plugin
# falls back to sacct by itself.
slurm-status-command: squeue
# sbatch --requeue: SLURM may requeue a job after a node failure or a preemption (where the
# site's PreemptMode is REQUEUE); snakemake keeps waiting for it, and it resumes too
slurm-requeue: true

# Only training goes to SLURM: every other rule is a local rule (seconds each, on the submitting
# host). The training rules are generated, one per group (train_<method>_..._seeds<a>_<b>), so
# their site settings live here in default-resources rather than under set-resources.
default-resources:
  # minutes / MB per job; each training rule sets its own from its group's size and step count
  runtime: 30
  mem_mb: 2000
  # one torch thread per group (the rules' threads: 1)
  cpus_per_task: 1
  ?if os.environ.get("TD3_SLURM_ACCOUNT"):
    slurm_account: ?os.environ["TD3_SLURM_ACCOUNT"]
  ?if os.environ.get("TD3_SLURM_PARTITION"):
    slurm_partition: ?os.environ["TD3_SLURM_PARTITION"]
