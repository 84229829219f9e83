# Every figure and table of the study: one rule per entry of the registry, workflow/td3workflow/exhibits.py
# (which also gives `rule all` its targets, the report its captions and the tests their files). A rule
# reads only the tidy tables of its own experiments; the shared modules its script imports are inputs
# too, so changing one reruns the exhibits that use it and nothing upstream. All run in seconds: on a
# cluster they run on the submitting host (localrule), not as jobs of their own.


for _exhibit in exhibits.EXHIBITS:
    if _exhibit.from_actors:
        continue  # Figure 1, below

    rule:
        name:
            _exhibit.name
        input:
            unpack(lambda wildcards, ex=_exhibit: targets.exhibit_inputs(PLAN, ex, env_of(wildcards), REFERENCE_CSVS)),
            code=exhibits.shared_code(_exhibit.script_path()),
        output:
            **exhibit_outputs(_exhibit),
        log:
            f"results/logs/exhibits/{{envdir}}{_exhibit.name}.log",
        localrule: True
        conda:
            "../envs/td3.yaml"
        params:
            **dict(_exhibit.params),
            **{key: SETTINGS.get(key) for key in _exhibit.settings},
            # The script path is read when the job runs (the loop has moved on): from params.
            script=_exhibit.script or _exhibit.name,
            # The experiment it reads (its first shown on the task): its caption names its seeds and steps.
            experiment=lambda wildcards, ex=_exhibit: PLAN.exhibit_experiments(ex, env_of(wildcards))[0],
        script:
            "../scripts/{params.script}.py"


# Figure 1: the Reacher-v5 scene and the learning curve's first TD3 run reaching a target (its actor).
# The submitting host has workflow/setup.sh's offscreen OpenGL libraries.
rule fig1:
    input:
        actor=lambda wildcards: f"{targets.render_run(PLAN, env_of(wildcards)).dir}/actor.pt",
        run_json=lambda wildcards: f"{targets.render_run(PLAN, env_of(wildcards)).dir}/run.json",
    output:
        **exhibit_outputs(exhibits.BY_NAME["fig1"]),
    log:
        "results/logs/exhibits/{envdir}fig1.log",
    localrule: True
    conda:
        "../envs/td3.yaml"
    threads: 1
    params:
        seed=1000,  # an episode (target position) the policy never trained on
        frames=8,
    shell:
        # MuJoCo's offscreen renderer without a display: EGL (Mesa, software) by default.
        "MUJOCO_GL=${{MUJOCO_GL:-egl}} python -m td3core render"
        " --out-scene {output.fig1_scene_png} --actor {input.actor}"
        " --out-filmstrip {output.fig1_filmstrip_png} --gif {output.gif}"
        " --seed {params.seed} --frames {params.frames} > {log} 2>&1"
