# The paper scale's Table 3 part (docs/results/paper/PLAN.md): the experiments of Table 3 and
# Figures 3 and 7-9 (learning_curve, ablations, ddpg_baseline, returns_table, overestimation), as
# config.yaml declares them; the paper scale's other experiments wait for their own parts. Used on
# top of config.yaml:  --configfile config.yaml docs/results/paper/table3.yaml
experiments:
  policy_delay: {enabled: false}
  target_fixed_policy: {enabled: false}
  target_learned_policy: {enabled: false}
  delay_tau_grid: {enabled: false}
  smoothing_noise: {enabled: false}
