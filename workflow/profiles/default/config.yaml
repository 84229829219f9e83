# Local settings, picked up automatically (snakemake looks for workflow/profiles/default).
# Site settings live here, not in config.yaml; a cluster profile lives in workflow/profiles/slurm.
cores: 2                   # this machine's cores; each training run uses one thread
printshellcmds: true
rerun-incomplete: true     # a killed run is re-started and resumes from its checkpoint
keep-going: true           # one failed run does not stop the other runs
# Code changes rerun only the rules whose script changed (figure scripts, not training: the
# train rule is a shell command and td3core is not tracked; after changing the training core
# use --forcerun train). Shared plotting/statistics modules are declared inputs of the figures.
rerun-triggers: [mtime, params, input, software-env, code]
show-failed-logs: true
