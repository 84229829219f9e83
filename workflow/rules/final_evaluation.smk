# The final evaluation of every run (td3core.final_eval): its actor on N deterministic episodes whose
# initial states (Reacher's targets) every run of the study shares. A rule of its own on the run's
# actor.pt, so that adding it, or changing N (scales.<scale>.final_episodes), retrains nothing.


rule final_evaluation:
    input:
        actor="results/runs/{run}/actor.pt",
        info="results/runs/{run}/run.json",
    output:
        "results/runs/{run}/final_evaluation.csv",
    log:
        "results/logs/final_evaluation/{run}.log",
    benchmark:
        "results/benchmarks/final_evaluation/{run}.tsv"
    wildcard_constraints:
        run=r".+/seed[0-9]+",
    conda:
        "../envs/td3.yaml"
    threads: 1
    resources:
        runtime=10,
        mem_mb=1500,
    params:
        episodes=SETTINGS["final_episodes"],
        run_dir=lambda wildcards: f"results/runs/{wildcards.run}",
    shell:
        "python -m td3core evaluate --run {params.run_dir} --episodes {params.episodes} > {log} 2>&1"
