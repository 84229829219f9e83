$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  The study configuration (config.yaml). Every level rejects unknown keys so that a typo stops
  the workflow before any job runs instead of being silently ignored.
type: object
additionalProperties: false
required: [experiments]

$defs:
  method:
    # No enum here: the methods are td3core.config.METHODS, and study_grid.check_config rejects
    # any other name (naming the key), so the list is written once.
    type: string
  per_scale_int:
    description: >
      an integer for each of the study's scales; locomotion (the study's experiments on other
      tasks) and horizon (TD3 and its ablations trained longer) are optional: an experiment runs
      at such a scale only if it names it
    type: object
    additionalProperties: false
    required: [paper, verify, quick, smoke]
    properties:
      paper: {type: integer, minimum: 1}
      verify: {type: integer, minimum: 1}
      quick: {type: integer, minimum: 1}
      smoke: {type: integer, minimum: 1}
      locomotion: {type: integer, minimum: 1}
      horizon: {type: integer, minimum: 1}
  seeds:
    description: >
      a number n (seeds 0 .. n-1), ranges and seeds as text ("10-19", "0,3,5-7"), or a list of
      seeds ([10, 11, 12])
    oneOf:
      - {type: integer, minimum: 1}
      - {type: string, pattern: "^ *[0-9]+( *- *[0-9]+)?( *, *[0-9]+( *- *[0-9]+)?)* *$"}
      - {type: array, minItems: 1, uniqueItems: true, items: {type: integer, minimum: 0}}
  per_scale_seeds:
    description: the seeds of each of the study's scales (per_scale_int's scales)
    type: object
    additionalProperties: false
    required: [paper, verify, quick, smoke]
    properties:
      paper: {$ref: "#/$defs/seeds"}
      verify: {$ref: "#/$defs/seeds"}
      quick: {$ref: "#/$defs/seeds"}
      smoke: {$ref: "#/$defs/seeds"}
      locomotion: {$ref: "#/$defs/seeds"}
      horizon: {$ref: "#/$defs/seeds"}
  per_scale_period:
    description: >
      steps between value measurements, per scale; a scale not named measures at the run's last
      step only
    type: object
    additionalProperties: false
    properties:
      paper: {type: integer, minimum: 1}
      verify: {type: integer, minimum: 1}
      quick: {type: integer, minimum: 1}
      smoke: {type: integer, minimum: 1}
      locomotion: {type: integer, minimum: 1}
      horizon: {type: integer, minimum: 1}
  task_list:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string}
  scale_settings:
    description: settings passed to every training run at one scale
    type: object
    additionalProperties: false
    properties:
      # eval_every, eval_episodes, checkpoint_every, precision and measurement's three: not named,
      # td3core.config.TD3Config's default (the TD3 paper's protocol; study_grid.prepare fills it in)
      eval_every: {type: integer, minimum: 1, description: "--eval-every"}
      eval_episodes: {type: integer, minimum: 1, description: "--eval-episodes"}
      final_episodes:
        description: >
          episodes of every run's final evaluation (python -m td3core evaluate): its final actor on
          episodes whose initial states every run shares; a rule of its own, so changing it retrains nothing
        type: integer
        minimum: 1
        default: 100
      start_steps:
        description: "--start-steps; omitted (null) = the method's preset (1000)"
        type: [integer, "null"]
        minimum: 0
        default: null
      checkpoint_every: {type: integer, minimum: 0, description: "--checkpoint-every (0 = never)"}
      group_seeds:
        description: >
          runs of one configuration that differ only in seed are trained together, at most this
          many per job (one process, batched networks: td3core --seeds); 1 = one job per run
        type: integer
        minimum: 1
        default: 10
      precision:
        description: >
          --precision of every training run: fp32; bf16 (the wide products on bf16 operands); auto
          (the faster of the two on the CPU a run starts on, recorded in its run.json). No enum:
          the names are td3core.config.PRECISIONS, checked by study_grid.check_config
        type: string
      plan:
        description: >
          the scale's pre-registered primary analysis: TD3 paired by seed with each method of
          `compare` on the final evaluation of `seeds` (a range "0-9" or a list), Holm over those
          comparisons, as `file` (its PLAN.md) fixes it; a comparison exhibit that holds fewer of
          them says so in the exhibit
        type: object
        additionalProperties: false
        required: [file, compare, seeds]
        properties:
          file: {type: string}
          compare: {type: array, minItems: 1, items: {type: string}}
          seeds: {type: string, description: "the seeds as text: a range \"0-9\" or \"0,3,5-7\""}
          order:
            description: the order its runs train in, by method (study_cost.py --next-part's default --order)
            type: array
            items: {type: string}
      reference_steps:
        description: steps at which the reference comparison table compares with published curves
        type: array
        items: {type: integer, minimum: 0}
        default: [100000, 200000, 500000]
      measurement:
        description: >
          how every run measures its value estimate against the true value (when: each
          experiment's measure_every, and always the run's last step)
        type: object
        additionalProperties: false
        default: {}
        properties:
          value_states: {type: integer, minimum: 1, description: "--value-states"}
          true_value_rollouts: {type: integer, minimum: 1, description: "--true-value-rollouts"}
          true_value_horizon: {type: integer, minimum: 1, description: "--true-value-horizon"}
  experiment:
    type: object
    additionalProperties: false
    required: [methods, seeds, steps]
    properties:
      kind:
        description: >
          train: ordinary training runs (workflow/rules/train.smk);
          fixed_policy: critic-only runs on the final actor of `actor_from` (trained as groups of their own, workflow/rules/train.smk)
        type: string
        enum: [train, fixed_policy]
        default: train
      enabled:
        description: false drops the experiment (and its figures) from `rule all`
        type: boolean
        default: true
      actor_from:
        description: >
          fixed_policy only (an error elsewhere); experiment whose first method's run with the same
          seed provides the actor (td3 in config.yaml); it needs at least as many seeds
        type: string
      methods:
        type: array
        minItems: 1
        items: {$ref: "#/$defs/method"}
      envs:
        description: >
          gymnasium MuJoCo tasks (python -m td3core train --env-id); the study's Reacher-v5 has its
          runs, tables and figures in results/{runs,tables,figures}/ themselves, any other task's
          live under a folder named after it. A list (every scale) or a list per scale (a scale not named: [Reacher-v5])
        default: [Reacher-v5]
        oneOf:
          - {$ref: "#/$defs/task_list"}
          - type: object
            additionalProperties: false
            properties:
              paper: {$ref: "#/$defs/task_list"}
              verify: {$ref: "#/$defs/task_list"}
              quick: {$ref: "#/$defs/task_list"}
              smoke: {$ref: "#/$defs/task_list"}
              locomotion: {$ref: "#/$defs/task_list"}
              horizon: {$ref: "#/$defs/task_list"}
      tau:
        description: target update rates; "default" = the method's preset
        type: array
        minItems: 1
        default: [default]
        items:
          oneOf:
            - {type: number, exclusiveMinimum: 0, maximum: 1}
            - {type: string, const: default}
      d:
        description: policy delays; "default" = the method's preset
        type: array
        minItems: 1
        default: [default]
        items:
          oneOf:
            - {type: integer, minimum: 1}
            - {type: string, const: default}
      grid:
        description: >
          more axes, beside methods, tau and d: any other TD3Config hyper-parameter and the values
          it takes, e.g. {policy_noise: [0.1, 0.2, 0.4]} (study_grid.check_config checks the fields
          and the values' types). A run's folder names a field only where it differs from the
          method's preset, so a cell equal to another experiment's run is that run
        type: object
        additionalProperties: {type: array, minItems: 1}
      budget:
        description: >
          a budget of config `budgets` that gives the experiment's seeds and steps; its own seeds
          and steps, if any, add scales to it (or replace one)
        type: string
      seeds:
        description: >
          the seeds per scale: a number n (seeds 0 .. n-1), "10-19", or a list; seed s of every
          method shares its initial actor, environment seeds and evaluation episodes
        $ref: "#/$defs/per_scale_seeds"
      method_seeds:
        description: >
          per scale, the seeds of some of the experiment's methods where they differ from its
          seeds, e.g. {paper: {ddpg: "0-3"}}: a scale trained in parts holds some methods on fewer
          seeds so far (study_cost.py --next-part writes it for the tables of the runs that are in)
        type: object
        additionalProperties:
          type: object
          additionalProperties: {$ref: "#/$defs/seeds"}
      steps:
        description: environment steps per run, per scale
        $ref: "#/$defs/per_scale_int"
      measure_every:
        description: >
          the steps this experiment's exhibits read value measurements at: every this many steps
          (per scale); absent, or a scale not named: the final step only. A run shared by several
          experiments measures at the union of theirs, and always at its last step
        $ref: "#/$defs/per_scale_period"

properties:
  scale:
    description: scale preset, chosen with --config scale=paper|verify|quick|smoke|locomotion|horizon
    type: string
    enum: [paper, verify, quick, smoke, locomotion, horizon]
    default: paper
  tables_from:
    description: >
      a folder of tidy tables ({experiment}_{evaluations,values,runs}.csv, e.g.
      docs/results/verify/tables): build every figure and table from them instead of from run
      folders, training nothing (Figure 1's renders need the runs' actors and are skipped)
    type: [string, "null"]
    default: null
  device:
    description: passed to every training run as --device
    type: string
    enum: [auto, cpu, cuda]
    default: cpu
  scales:
    type: object
    additionalProperties: false
    default: {}
    properties:
      paper: {$ref: "#/$defs/scale_settings", default: {}}
      verify: {$ref: "#/$defs/scale_settings", default: {}}
      quick: {$ref: "#/$defs/scale_settings", default: {}}
      smoke: {$ref: "#/$defs/scale_settings", default: {}}
      locomotion: {$ref: "#/$defs/scale_settings", default: {}}
      horizon: {$ref: "#/$defs/scale_settings", default: {}}
  budgets:
    description: >
      the study's budgets, seeds and steps per scale, each shared by the experiments that name it
      (experiments.<name>.budget), so that a budget is written once
    type: object
    default: {}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [seeds, steps]
      properties:
        seeds: {$ref: "#/$defs/per_scale_seeds"}
        steps: {$ref: "#/$defs/per_scale_int"}
  experiments:
    description: >
      the study's experiments, by name (lower case, digits and underscores); the exhibits name the
      experiments they show (workflow/td3workflow/exhibits.py), and an experiment no exhibit names still
      trains its runs and writes its tidy tables
    type: object
    minProperties: 1
    additionalProperties: false
    patternProperties:
      "^[a-z][a-z0-9_]*$": {$ref: "#/$defs/experiment"}
