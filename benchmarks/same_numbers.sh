#!/usr/bin/env bash
# Whether two checkouts of td3core compute the same numbers: a short TD3 and a DDPG group (seeds 0-1,
# 2,500 steps, value measurements every 1,000) trained by each, side by side, with this .venv; then
# evaluations.csv and values.csv compared byte for byte, actor.pt and critic.pt tensor for tensor (their
# zip bytes differ between any two runs: torch.save names the archive after a temporary file), and
# run.json's config and keys (new keys are listed, a lost one is a difference). A refactor must
# leave every number the same.
#
#   bash benchmarks/same_numbers.sh OLD_CHECKOUT NEW_CHECKOUT     # e.g. a git worktree at the old commit
set -euo pipefail
OLD=$(cd "$1" && pwd)
NEW=$(cd "$2" && pwd)
PY=$(cd "$(dirname "$0")/.." && pwd)/.venv/bin/python
OUT=$(mktemp -d)
run() { # run SIDE CHECKOUT METHOD: PYTHONPATH puts that checkout's td3core before the installed one
  (cd "$OUT" && PYTHONPATH=$2 "$PY" -m td3core train --method "$3" --seeds 0-1 --out "$OUT/$1-$3/seed{seed}" \
    --total-steps 2500 --eval-every 500 --measure-every 1000 --true-value-rollouts 20 --value-states 500 \
    --checkpoint-every 1000 --threads 1 --device cpu --no-live-view >"$OUT/$1-$3.log" 2>&1)
}
for method in td3 ddpg; do
  run old "$OLD" "$method" &
  run new "$NEW" "$method" &
  wait
done
"$PY" - "$OUT" <<'PY'
import filecmp, json, sys
from pathlib import Path

import torch

out, same = Path(sys.argv[1]), True
for method in ("td3", "ddpg"):
    for seed in (0, 1):
        a, b = out / f"old-{method}/seed{seed}", out / f"new-{method}/seed{seed}"
        checks = {f: filecmp.cmp(a / f, b / f, shallow=False) for f in ("evaluations.csv", "values.csv")}
        for f in ("actor.pt", "critic.pt"):
            x, y = torch.load(a / f, weights_only=True), torch.load(b / f, weights_only=True)
            checks[f] = x.keys() == y.keys() and all(torch.equal(x[k], y[k]) for k in x)
        ja, jb = (json.loads((d / "run.json").read_text()) for d in (a, b))
        # Keys may be added (a new record), never lost; the config must be the same.
        checks["run.json config, and every old key kept"] = set(ja) <= set(jb) and ja["config"] == jb["config"]
        for name, ok in checks.items():
            print(f"{method} seed {seed} {name}: {'the same' if ok else 'DIFFERENT'}")
            same &= ok
        if added := [k for k in jb if k not in ja]:
            print(f"{method} seed {seed} run.json keys added: {', '.join(added)}")
print("the same numbers" if same else "DIFFERENT numbers")
sys.exit(0 if same else 1)
PY
