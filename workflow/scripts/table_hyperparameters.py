"""Tables 1 and 2: the hyper-parameters and network architectures the runs actually used.

Read from the runs' run.json (flattened into <experiment>_runs.csv by aggregate_runs.py), never
typed by hand: a preset or CLI change shows up here.
"""

import pandas as pd

from td3workflow import joblog, table_text

# Display names for run.json config fields; fields not listed appear under their own name.
LABELS = {
    "critic_lr": "Critic learning rate",
    "critic_weight_decay": "Critic L2 regularisation",
    "actor_lr": "Actor learning rate",
    "tau": "Target update rate (tau)",
    "batch_size": "Batch size",
    "policy_delay": "Policy frequency (d)",
    "clipped_double_q": "Clipped double Q",
    "target_policy_smoothing": "Target policy smoothing",
    "policy_noise": "Policy noise (std, x max action)",
    "noise_clip": "Noise clip",
    "expl_noise": "Exploration noise (std)",
    "discount": "Discount factor",
    "hidden": "Hidden layers",
    "critic_action_layer": "Critic layer taking the action",
    "start_steps": "Random-action start steps",
    "buffer_size": "Replay buffer size",
    "total_steps": "Environment steps",
    "eval_every": "Evaluation period",
    "eval_episodes": "Evaluation episodes",
    "env_id": "Environment",
}
SKIP = {"seed", "method"}  # per-run labels, not hyper-parameters


def _values(series: pd.Series) -> str:
    vals = list(dict.fromkeys(series.astype(str)))
    return " / ".join(vals)


def table1(runs: pd.DataFrame) -> pd.DataFrame:
    cfg = [c for c in runs.columns if c.startswith("config.") and c[7:] not in SKIP]
    order = [f"config.{k}" for k in LABELS if f"config.{k}" in cfg] + [c for c in cfg if c[7:] not in LABELS]
    methods = list(dict.fromkeys(runs["method"]))
    rows = []
    for c in order:
        row = {"hyper-parameter": LABELS.get(c[7:], c[7:])}
        for m in methods:
            row[m] = _values(runs.loc[runs["method"] == m, c])
        rows.append(row)
    rows.append(
        {
            "hyper-parameter": "Threads / device",
            **{
                m: _values(
                    runs.loc[runs["method"] == m, "threads"].astype(str)
                    + " / "
                    + runs.loc[runs["method"] == m, "device"].astype(str)
                )
                for m in methods
            },
        }
    )
    return pd.DataFrame(rows)


def _layers(hidden, in_dim, out_dim, action_at=None, out_act="Identity"):
    """['(S, 256)', 'ReLU', ...]; action_at: index of the layer whose input also gets A."""
    sizes = [int(h) for h in str(hidden).split(",")]
    widths = [in_dim] + sizes
    out = []
    for i, h in enumerate(sizes):
        fan_in = f"{widths[i]} + A" if action_at == i else f"{widths[i]}"
        out += [f"({fan_in}, {h})", "ReLU"]
    out += [f"({sizes[-1]}, {out_dim})", out_act]
    return out


def table2(runs: pd.DataFrame) -> pd.DataFrame:
    """One column pair (critic, actor) per distinct architecture, naming the methods using it."""
    keys = ["config.hidden", "config.critic_action_layer", "config.clipped_double_q"]
    keys = [k for k in keys if k in runs.columns]
    cols = {}
    for values, group in runs.groupby(keys, sort=False):
        values = dict(zip(keys, values if isinstance(values, tuple) else (values,)))
        methods = ", ".join(dict.fromkeys(group["method"]))
        hidden = values["config.hidden"]
        action_at = int(values.get("config.critic_action_layer", 0))
        n_critics = 2 if str(values.get("config.clipped_double_q", True)) == "True" else 1
        critic = _layers(hidden, "S", 1, action_at=action_at)
        cols[f"Critic x{n_critics} ({methods})"] = critic
        cols[f"Actor ({methods})"] = _layers(hidden, "S", "A", out_act="Tanh")
    n = max(len(v) for v in cols.values())
    return pd.DataFrame({k: v + [""] * (n - len(v)) for k, v in cols.items()})


if __name__ == "__main__":
    joblog.to_log(snakemake)  # noqa: F821 (snakemake script)
    runs = pd.read_csv(snakemake.input.runs)  # noqa: F821
    # Two exhibits, one script: the rule's name says which table (workflow/td3workflow/exhibits.py).
    first = snakemake.rule == "table1_hyperparameters"  # noqa: F821
    t = table1(runs) if first else table2(runs)
    t.to_csv(snakemake.output.csv, index=False)  # noqa: F821
    table_text.to_markdown(t, snakemake.output.md, **({"float_format": "{:g}"} if first else {}))  # noqa: F821
