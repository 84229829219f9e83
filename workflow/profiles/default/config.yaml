# Local settings, picked up automatically (snakemake looks for workflow/profiles/default).
# Site settings live here, not in config.yaml; a cluster profile lives in workflow/profiles/slurm.
cores: 2                   # this machine's cores; each training run uses one thread
printshellcmds: true
rerun-incomplete: true     # a killed run is re-started and resumes from its checkpoint
keep-going: true           # one failed run does not stop the other runs
# Code changes rerun only the rules whose script changed (figure scripts, not training: the
# training rules, one per group, train_<method>_tau..._seeds<a>_<b>, are shell commands and td3core
# is not tracked). A group's job never overwrites a finished run, so forcing those rules retrains
# nothing: after changing the training core, delete the run folders (rm -r results/runs, or one
# run's folder; docs/workflow.md). Shared plotting/statistics modules are declared inputs of the figures.
rerun-triggers: [mtime, params, input, software-env, code]
show-failed-logs: true
