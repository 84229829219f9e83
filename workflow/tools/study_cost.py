"""What a scale of the study costs, before running it (the model: workflow/lib/cost.py).

    python workflow/tools/study_cost.py --scale paper [--cores 2] [--per-experiment]

Prints the runs after de-duplication, the groups (jobs) they train in, the environment steps and
the estimated core-hours of training and of value measurements, at the rates finished runs under
results/runs measured (else the planning defaults), and the wall time on N cores.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "lib"))  # the workflow's library
import study_config  # noqa: E402
import study_grid  # noqa: E402
from cost import cost, measurement_rates, throughput  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scale", choices=study_config.SCALES, help="default: config.yaml's scale")
    p.add_argument("--config", type=Path, default=study_config.CONFIG, help="default: config.yaml")
    p.add_argument(
        "--results",
        type=Path,
        default=Path("results"),
        help="folder with finished runs to measure throughput from (default results/)",
    )
    p.add_argument("--steps-per-second", type=float, help="override the throughput per core")
    p.add_argument("--measurement-us", type=float, help="override the cost of a Reacher copy-step (microseconds)")
    p.add_argument("--cores", type=int, default=2, help="cores for the wall-time estimate (default 2)")
    p.add_argument("--per-experiment", action="store_true", help="also list each experiment")
    args = p.parse_args(argv)

    try:
        config = study_config.load_config(args.config, scale=args.scale)
    except study_config.ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    scale = config["scale"]
    c = cost(config, study_grid.load_presets(), scale)
    sps, source = throughput(args.results, args.steps_per_second)
    train_h = c["learning_steps"] / sps / 3600
    rates = measurement_rates(args.results)
    if args.measurement_us:
        rates[True] = (args.measurement_us * 1e-6, "given with --measurement-us")
    measure_h = sum(c["measurement_copy_steps"][k] * rates[k][0] for k in (True, False)) / 3600
    print(
        f"scale {scale}: {c['runs']} runs after de-duplication "
        f"({c['cells']} experiment cells; {c['train_runs']} training runs"
        + (f" + {c['fixed_policy_runs']} fixed-policy critic runs" if c["fixed_policy_runs"] else "")
        + f"), trained in {c['groups']} groups (jobs)"
    )
    print(f"  environment steps: {c['steps']:,} ({c['learning_steps']:,} learning steps, after the start steps)")
    print(f"  training: {train_h:,.1f} core-hours at {sps:.0f} learning member-steps/s per core, {source}")
    kinds = [(True, "Reacher"), (False, "other tasks")]
    per_kind = ", ".join(
        f"{name} {c['measurement_copy_steps'][k]:,} copy-steps at {1e6 * rates[k][0]:.0f} us ({rates[k][1]})"
        for k, name in kinds
        if c["measurement_copy_steps"][k]
    )
    print(f"  value measurements: {c['measurements']:,}, {measure_h:,.1f} core-hours ({per_kind or 'none'})")
    total_h = train_h + measure_h
    print(
        f"  estimated cost: {total_h:,.1f} core-hours; about {total_h / args.cores:,.1f} h wall on {args.cores} cores"
    )
    if args.per_experiment:
        print("  per experiment (runs shared between experiments are listed under each):")
        for name, e in c["per_experiment"].items():
            print(f"    {name:24s} {e['cells']:4d} cells {e['runs']:4d} runs {e['steps']:>13,} steps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
