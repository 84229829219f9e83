# The study, declared as experiments. Validated against workflow/schemas/config.schema.yaml
# (unknown keys, wrong types and unknown methods stop the workflow before any job runs).
#
# Pick a scale on the command line:   snakemake --config scale=quick
#   paper  the study's own scale (10 seeds x 500k steps)
#   verify the study's findings at 10 seeds and 30k steps; its results ship in docs/results/verify/
#   quick  every figure and table at reduced scale
#   smoke  a few thousand steps per run, the whole DAG (used by the tests)
#   locomotion  the TD3 paper's value experiments on Hopper-v5 and Walker2d-v5 (its Figures 1
#          and 3) and TD3's learning curves there; only the experiments that name this scale run
#          at it; results ship in docs/results/locomotion/
#   horizon  TD3 and its ablations at 45k steps: the study's question later in training; results
#          ship in docs/results/horizon/
# What a scale costs on your machine (docs/workflow.md):   python workflow/tools/study_cost.py --scale paper
#
# A run is identified by its parameters (method, tau, d, steps, seed), not by the figure that
# asks for it: e.g. td3-dp is td3 with d = 1, and the td3 default run is shared by every figure.
# Site settings (cores, executor, ...) live in workflow/profiles/, not here.

scale: paper

# Passed to every training run as --device (auto, cpu or cuda).
device: cpu

# Settings of every training run at each scale, so that one run serves every figure
# (curves and value-estimate figures read the same run).
#   group_seeds: the runs of one configuration that differ only in seed train together, this many
#     at most per job (one process, batched networks; each still writes its own run folder);
#     1 = one job per run.
#   precision: fp32 (default), bf16 (the update's wide products on bf16 operands) or auto (bf16
#     on CPUs with bf16 instructions, AMX or avx512_bf16, where it is 1.65-1.7x faster; fp32 on
#     CPUs without them, where bf16 is emulated; runtime.choose_precision; run.json records it).
scales:
  paper:                      # the TD3 paper's protocol: what a scale leaves out is TD3Config's
    # default (td3core/config.py: evaluate every 5000 steps over 10 episodes, checkpoint every
    # 50000, measure over 10000 replay states and 1000 rollouts), group_seeds and reference_steps
    # the schema's.
    # One precision for every run and every pair, whatever CPU a part trains on (the paper
    # scale trains in parts on several CPU kinds; auto would pick bf16 on some): docs/results/paper/PLAN.md.
    precision: fp32
    # One job per run: fp32 groups gain little from batching (docs/performance.md), and a part
    # sized to a machine's hours then holds any number of whole 0.5M runs.
    group_seeds: 1
    # The pre-registered primary analysis (docs/results/paper/PLAN.md): TD3 paired by seed with
    # each method of `compare` on the final evaluation of these seeds, Holm over these comparisons
    # (workflow/tools/table3_verdicts.py; a comparison exhibit holding others says so); `order`:
    # the order its parts train the methods in (study_cost.py --next-part's default --order).
    plan:
      file: docs/results/paper/PLAN.md
      compare: [td3-cdq, td3-dp, td3-tps, ddpg]
      seeds: 0-9
      order: [td3, ddpg, td3-tps, td3-dp, td3-cdq, ourddpg]
  verify:                     # 10 seeds of every Table 3 method
    eval_every: 1000          # the last 10 evaluations (final score) are the last third of a run
    eval_episodes: 10
    checkpoint_every: 10000
    group_seeds: 5            # 5-seed groups pack the two cores better than 10-seed ones
    precision: auto
    reference_steps: [10000, 20000, 30000]
    measurement:
      value_states: 10000
      true_value_rollouts: 500
      true_value_horizon: 500
  quick:
    eval_every: 2500
    eval_episodes: 10
    checkpoint_every: 10000
    reference_steps: [20000, 40000]
    measurement:
      value_states: 10000
      true_value_rollouts: 500    # fewer rollouts than paper (noisier), but the full horizon:
      true_value_horizon: 500     # 0.99^300 = 5% of the value would be cut off (biased)
  smoke:
    eval_every: 1000
    eval_episodes: 2
    final_episodes: 5
    start_steps: 500
    checkpoint_every: 1000
    reference_steps: [0]
    measurement:
      value_states: 500
      true_value_rollouts: 10
      true_value_horizon: 500     # as at every scale (0.08 s per measurement at 10 rollouts)
  locomotion:                 # Hopper-v5 and Walker2d-v5
    eval_every: 5000          # the authors' evaluation grid: their curves compare step for step
    eval_episodes: 10
    checkpoint_every: 25000
    group_seeds: 5
    precision: auto
    reference_steps: [50000, 100000, 125000]
    # start_steps: the task's own (25,000 on locomotion, td3core.config.task_defaults)
    measurement:
      value_states: 10000
      true_value_rollouts: 200    # a rollout steps the task's own gymnasium step (no C batch):
      true_value_horizon: 500     # ~10 s per member per measurement; falls end rollouts early

  horizon:                    # TD3 and its ablations, 20 seeds x 45k: do the components matter later?
    eval_every: 2500          # the PoI-against-steps exhibit reads every evaluation
    eval_episodes: 10
    checkpoint_every: 25000
    group_seeds: 5            # 16 groups of 5: TD3-DP's slower updates still pack 2 cores evenly
    precision: auto
    reference_steps: [30000, 45000]   # the verify scale's last step, and this scale's
    # The pre-registered replication (docs/results/horizon/PLAN.md, replication_verdicts.py).
    plan: {file: docs/results/horizon/PLAN.md, compare: [td3-cdq, td3-dp, td3-tps], seeds: 10-19}
    measurement:              # the final step only (ablations reads no measurements over time)
      value_states: 10000
      true_value_rollouts: 500
      true_value_horizon: 500

# The study's budgets: seeds and steps per scale, each written once and named by the experiments
# that share it (experiments.<name>.budget); an experiment's own seeds/steps add or replace scales.
budgets:
  table3:                    # the study's Table 3: 10 seeds x 0.5M steps (verify: 10 x 30k)
    seeds: {paper: 10, verify: 10, quick: 3, smoke: 2}
    steps: {paper: 500000, verify: 30000, quick: 40000, smoke: 2000}

# Each experiment is a grid methods x tau x d x seeds at a number of steps, both per scale.
# tau / d: "default" means the method's own preset value (td3: tau 0.005, d 2; ddpg: tau 0.001, d 1).
# grid: more axes, any other TD3Config field and its values, e.g. {policy_noise: [0.1, 0.2, 0.4]}
# (docs/workflow.md "Experiments, runs and de-duplication").
# seeds: n (seeds 0 .. n-1), a range "10-19" or a list. envs: the gymnasium MuJoCo tasks (default [Reacher-v5]; another task's
# runs, tables and figures go to results/*/<task>/, see docs/workflow.md "Tasks other than Reacher").
experiments:
  learning_curve:            # Fig 7: learning curve of TD3
    methods: [td3]
    envs: {locomotion: [Hopper-v5, Walker2d-v5]}
    budget: table3
    seeds: {locomotion: 5}   # and the locomotion scale
    steps: {locomotion: 125000}
  ablations:                 # Fig 8: TD3 against TD3 without CDQ, DP or TPS
    methods: [td3, td3-cdq, td3-dp, td3-tps]
    budget: table3
    seeds: {horizon: 20}     # and the horizon scale: 0-9, then 10-19 pre-registered (its PLAN.md)
    steps: {horizon: 45000}  # its size: docs/results/horizon/README.md
  ddpg_baseline:             # Fig 9: TD3 settings against DDPG (paper settings) and OurDDPG
    methods: [td3, ourddpg, ddpg]
    budget: table3
  policy_delay:              # Fig 6: TD3 with policy delay d in {1, 2, 4}
    methods: [td3]
    d: [1, 2, 4]
    budget: table3
  returns_table:             # Table 3 (and its extended columns, PoI figure, reference table)
    methods: [td3, td3-cdq, td3-dp, td3-tps, ddpg, ourddpg]
    budget: table3

  # Value-estimation experiments (exhibits in workflow/td3workflow/exhibits.py). Their runs are
  # ordinary training runs with the measurement above, so they share runs with the curves.
  # measure_every: the steps an experiment's exhibits read measurements at (Figures 3-5 draw
  # curves); without it, the final step only (every run measures its last step: the d x tau grid
  # and the value-error exhibit read that). A run measures at the union of its experiments' steps.
  overestimation:            # Fig 3: value estimate vs true value, TD3 and OurDDPG
    methods: [td3, ourddpg]
    envs: {locomotion: [Hopper-v5, Walker2d-v5]}   # the TD3 paper's Figure 1
    budget: table3
    seeds: {locomotion: 5}
    steps: {locomotion: 125000}
    measure_every: {paper: 10000, verify: 10000, quick: 5000, smoke: 500, locomotion: 25000}
  target_fixed_policy:       # Fig 4: critic-only training of a fixed actor, per tau
    kind: fixed_policy
    actor_from: learning_curve   # the final actor of this experiment's td3 run with the same seed
    methods: [td3]
    tau: [1, 0.1, 0.01, 0.005]
    envs: {locomotion: [Walker2d-v5]}   # the TD3 paper's Figure 3 (left)
    seeds: {paper: 3, verify: 2, quick: 2, smoke: 1, locomotion: 2}
    # locomotion: the fixed actor acts from step 0; the critic learns after the 25,000 start steps
    # verify and locomotion: long enough, and measured often enough, to see whether each tau's
    # estimate settles at the true value (40k at verify; 150k = 125,000 critic updates at locomotion)
    steps: {paper: 500000, verify: 40000, quick: 20000, smoke: 1000, locomotion: 150000}
    measure_every: {paper: 10000, verify: 5000, quick: 5000, smoke: 500, locomotion: 12500}
  target_learned_policy:     # Fig 5: DDPG-style learner with tau in {1, 0.1, 0.01}
    methods: [ourddpg]
    tau: [1, 0.1, 0.01]
    envs: {locomotion: [Walker2d-v5]}   # the TD3 paper's Figure 3 (right)
    seeds: {paper: 10, verify: 3, quick: 2, smoke: 1, locomotion: 2}
    steps: {paper: 200000, verify: 20000, quick: 20000, smoke: 1000, locomotion: 100000}
    measure_every: {paper: 10000, verify: 10000, quick: 5000, smoke: 500, locomotion: 25000}
  delay_tau_grid:            # new: d x tau heat maps; its own, smaller budget at paper scale
    methods: [td3]
    d: [1, 2, 4, 8]
    tau: [0.001, 0.005, 0.01, 0.1]
    seeds: {paper: 3, verify: 1, quick: 1, smoke: 1}
    steps: {paper: 200000, verify: 10000, quick: 10000, smoke: 1000}
  smoothing_noise:           # new: TD3's value error against target smoothing's noise sigma
    methods: [td3]
    grid: {policy_noise: [0.1, 0.2, 0.4]}   # any TD3Config field can be an axis (schema: grid)
    budget: table3           # its steps; fewer seeds
    seeds: {paper: 3, verify: 5, quick: 2, smoke: 1}
