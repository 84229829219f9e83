# The tables of the runs in (python workflow/tools/study_cost.py --next-part): shipped, finished in
# results/runs, or planned in the next part.
experiments:
  learning_curve:
    methods:
    - td3
    method_seeds:
      paper:
        td3:
        - 0
        - 1
        - 2
        - 3
        - 4
        - 5
        - 6
        - 7
  ablations:
    methods:
    - td3
    - td3-cdq
    method_seeds:
      paper:
        td3:
        - 0
        - 1
        - 2
        - 3
        - 4
        - 5
        - 6
        - 7
        td3-cdq:
        - 0
        - 1
  ddpg_baseline:
    methods:
    - td3
    - ddpg
    method_seeds:
      paper:
        td3:
        - 0
        - 1
        - 2
        - 3
        - 4
        - 5
        - 6
        - 7
  returns_table:
    methods:
    - td3
    - td3-cdq
    - ddpg
    method_seeds:
      paper:
        td3:
        - 0
        - 1
        - 2
        - 3
        - 4
        - 5
        - 6
        - 7
        td3-cdq:
        - 0
        - 1
  overestimation:
    methods:
    - td3
    method_seeds:
      paper:
        td3:
        - 0
        - 1
        - 2
        - 3
        - 4
        - 5
        - 6
        - 7
