# The study's other exhibits: Figure 1 (the Reacher-v5 scene and a trained TD3 policy reaching
# its target) and Tables 1-2 (hyper-parameters and architectures, read from the runs' run.json).


# Seconds each (8 rendered frames; two small tables): on a cluster they run on the submitting
# host, which workflow/setup.sh gave the offscreen OpenGL libraries.
localrules:
    fig1_render,
    tables_hyperparameters,


rule fig1_render:
    input:
        actor=lambda wildcards: f"{render_run(env_of(wildcards)).dir}/actor.pt",
        run_json=lambda wildcards: f"{render_run(env_of(wildcards)).dir}/run.json",
    output:
        scene=report(
            "results/figures/{envdir}fig1_scene.png",
            caption="../report/fig1_scene.rst",
            category="Environment",
        ),
        filmstrip=report(
            "results/figures/{envdir}fig1_filmstrip.png",
            caption="../report/fig1_filmstrip.rst",
            category="Environment",
        ),
        gif=report(
            "results/figures/{envdir}fig1_reach.gif",
            caption="../report/fig1_reach.rst",
            category="Environment",
        ),
    log:
        "results/logs/figures/{envdir}fig1_render.log",
    conda:
        "../envs/td3.yaml"
    threads: 1
    params:
        seed=1000,  # an episode (target position) the policy never trained on
        frames=8,
    shell:
        # MuJoCo's offscreen renderer without a display: EGL (Mesa, software) by default.
        "MUJOCO_GL=${{MUJOCO_GL:-egl}} python -m td3core render"
        " --out-scene {output.scene} --actor {input.actor}"
        " --out-filmstrip {output.filmstrip} --gif {output.gif}"
        " --seed {params.seed} --frames {params.frames} > {log} 2>&1"


rule tables_hyperparameters:
    input:
        runs=tables("returns_table")["runs"],
    output:
        table1_csv=report(
            "results/tables/{envdir}table1_hyperparameters.csv",
            caption="../report/table1_hyperparameters.rst",
            category="Tables",
        ),
        table1_md="results/tables/{envdir}table1_hyperparameters.md",
        table2_csv=report(
            "results/tables/{envdir}table2_architecture.csv",
            caption="../report/table2_architecture.rst",
            category="Tables",
        ),
        table2_md="results/tables/{envdir}table2_architecture.md",
    log:
        "results/logs/tables/{envdir}tables_hyperparameters.log",
    conda:
        "../envs/td3.yaml"
    script:
        "../scripts/table_hyperparameters.py"
