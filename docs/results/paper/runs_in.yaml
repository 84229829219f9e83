# The tables of the runs in (python workflow/tools/study_cost.py --next-part): shipped, finished in
# results/runs, or planned in the next part.
experiments:
  ablations:
    methods:
    - td3
    - td3-cdq
    - td3-dp
    - td3-tps
    method_seeds:
      paper:
        td3-dp:
        - 0
        - 1
        - 2
        - 3
        - 4
        - 5
  ddpg_baseline:
    methods:
    - td3
    - ddpg
  returns_table:
    methods:
    - td3
    - td3-cdq
    - td3-dp
    - td3-tps
    - ddpg
    method_seeds:
      paper:
        td3-dp:
        - 0
        - 1
        - 2
        - 3
        - 4
        - 5
  overestimation:
    methods:
    - td3
