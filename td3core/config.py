"""Hyper-parameters of one run and the method presets (td3, its three ablations, OurDDPG, DDPG).

Each method is a named override of the TD3 defaults, so an ablation differs from TD3 in exactly the
fields its preset names. Nothing here imports torch: the workflow reads presets at parse time.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any


class ConfigError(ValueError):
    """A bad hyper-parameter or option; the message names it."""


@dataclass(frozen=True)
class TD3Config:
    """Every hyper-parameter that changes what a run computes."""

    method: str = "td3"
    """Preset the run started from (td3, td3-cdq, td3-dp, td3-tps, ourddpg, ddpg)."""
    seed: int = 0
    """Seeds torch, numpy and the training environment; the evaluation environment gets seed + 100."""
    env_id: str = "Reacher-v5"
    """Gymnasium MuJoCo task (any id gymnasium registers, e.g. Hopper-v5); it sets the default of start_steps."""
    total_steps: int = 1_000_000
    """Environment steps of training."""
    start_steps: int = 1000
    """Uniform random actions before the policy acts and updates begin (the authors' protocol sets it per task)."""
    eval_every: int = 5000
    """Evaluate every this many steps (and once before training)."""
    eval_episodes: int = 10
    """Deterministic-policy episodes per evaluation."""
    batch_size: int = 256
    """Minibatch size of each update."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity."""
    discount: float = 0.99
    """Gamma of the Bellman target."""
    tau: float = 0.005
    """Target update rate: theta' <- tau * theta + (1 - tau) * theta'; tau = 1 means no target network."""
    policy_delay: int = 2
    """d: the actor and all target networks update once every d critic updates (d = 1: no delay)."""
    clipped_double_q: bool = True
    """Twin critics, target uses the minimum of both; off = one critic, DDPG's target."""
    target_policy_smoothing: bool = True
    """Add clipped Gaussian noise to the target action."""
    policy_noise: float = 0.2
    """Std of target smoothing noise, times max action."""
    noise_clip: float = 0.5
    """Target smoothing noise is clipped to +-noise_clip times max action."""
    expl_noise: float = 0.1
    """Std of Gaussian exploration noise, times max action."""
    actor_lr: float = 3e-4
    """Adam learning rate of the actor."""
    critic_lr: float = 3e-4
    """Adam learning rate of the critic."""
    critic_weight_decay: float = 0.0
    """L2 penalty on the critic's weights (DDPG used 1e-2)."""
    hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of actor and critic (ReLU; tanh on the actor's output)."""
    critic_action_layer: int = 0
    """Hidden layer whose input gets the action: 0 = with the state (TD3), 1 = second layer (DDPG)."""
    checkpoint_every: int = 50_000
    """Save a resumable checkpoint every this many steps (0 = never)."""
    measure_every: tuple[int, ...] = ()
    """Measure value estimate vs true value at every multiple of each of these periods (steps; empty or 0 = never)."""
    measure_final: bool = False
    """Also measure at the last step (the workflow always does: every exhibit reads a run's final values)."""
    value_states: int = 10_000
    """Replay (s, a) pairs averaged for the value estimate."""
    true_value_rollouts: int = 1000
    """Monte Carlo rollouts for the true value, each started from a replay state."""
    true_value_horizon: int = 500
    """Rollout length for the true value; 0.99**500 = 0.0066, so the tail is negligible."""
    divergence_bound: float = 1e6
    """A run whose |Q| exceeds this, or becomes non-finite, stops and is recorded as diverged."""
    precision: str = "fp32"
    """fp32; bf16 (the update's hidden-layer products take bf16 inputs, accumulate in fp32); auto (the CPU's faster)."""

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["hidden"] = list(self.hidden)
        d["measure_every"] = list(self.measure_every)
        return d


FIELDS = {f.name: f for f in dataclasses.fields(TD3Config)}
# When to measure: it never changes what a run trains (the measurement has its own random
# streams), so a finished run or a checkpoint with another schedule is still the same run.
SCHEDULE_FIELDS = ("measure_every", "measure_final")


def measurement_due(measure_every, measure_final: bool, step: int, total_steps: int) -> bool:
    """Whether a run measures at `step`: a multiple of one of its periods, or its last step if measure_final."""
    return any(step % p == 0 for p in measure_every) or (measure_final and step == total_steps)


def measurement_steps(measure_every, measure_final: bool, total_steps: int) -> list[int]:
    """Every step a run of total_steps measures at (step 0 never: nothing has been learned)."""
    periodic = {s for p in measure_every for s in range(p, total_steps + 1, p)}
    return sorted(periodic | ({total_steps} if measure_final and total_steps else set()))


# auto is resolved when a run starts (resume.resolve_precision): a run always records fp32 or bf16.
PRECISIONS = ("fp32", "bf16", "auto")

# Each preset is a set of overrides of the TD3 defaults above.
METHODS: dict[str, dict[str, Any]] = {
    "td3": {},
    "td3-cdq": {"clipped_double_q": False},
    "td3-dp": {"policy_delay": 1},
    "td3-tps": {"target_policy_smoothing": False},
    "ourddpg": {"clipped_double_q": False, "policy_delay": 1, "target_policy_smoothing": False},
    # Lillicrap et al. (2016) settings, as in the TD3 authors' DDPG.py: action enters at the
    # second critic layer, Gaussian exploration instead of Ornstein-Uhlenbeck.
    "ddpg": {
        "clipped_double_q": False,
        "policy_delay": 1,
        "target_policy_smoothing": False,
        "hidden": (400, 300),
        "critic_action_layer": 1,
        "actor_lr": 1e-4,
        "critic_lr": 1e-3,
        "critic_weight_decay": 1e-2,
        "tau": 1e-3,
        "batch_size": 64,
    },
}


# The TD3 authors' protocol differs by task (their run_experiments.sh): 1e3 uniform random start
# steps on Reacher and the inverted pendulums, 25e3 on every other (locomotion) task. Applied over
# the TD3 defaults, under the method preset and any explicit setting (--start-steps still wins).
SHORT_START_TASKS = ("Reacher", "InvertedPendulum", "InvertedDoublePendulum")
LOCOMOTION_START_STEPS = 25_000


def task_defaults(env_id: str) -> dict[str, Any]:
    """The protocol settings of one task: {'start_steps': ...}."""
    family = env_id.split("-v")[0]
    return {"start_steps": 1000 if family in SHORT_START_TASKS else LOCOMOTION_START_STEPS}


def _coerce(name: str, value: Any) -> Any:
    """Convert a value from a CLI string or config file to the field's type, or raise naming it."""
    default = FIELDS[name].default
    if name == "measure_every":
        return _periods(value)
    try:
        if isinstance(default, bool):
            if isinstance(value, str):
                if value.lower() in ("1", "true", "yes", "on"):
                    return True
                if value.lower() in ("0", "false", "no", "off"):
                    return False
                raise ValueError(value)
            if isinstance(value, (bool, int)):
                return bool(value)
            raise ValueError(value)
        if isinstance(default, tuple):
            if isinstance(value, str):
                value = [v for v in value.replace(" ", "").split(",") if v]
            out = tuple(int(v) for v in value)
            if not out:
                raise ValueError(value)
            return out
        if isinstance(default, int):
            if isinstance(value, float) and not value.is_integer():
                raise ValueError(value)
            if isinstance(value, str):
                f = float(value)
                if not f.is_integer():
                    raise ValueError(value)
                return int(f)
            return int(value)
        if isinstance(default, float):
            return float(value)
        return str(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: cannot read {value!r} as {type(default).__name__}") from None


def _periods(value: Any) -> tuple[int, ...]:
    """measure_every from '10000', '5000,10000', 10000, [5000, 10000], 0 or '' (never): sorted, distinct."""
    items = value.replace(" ", "").split(",") if isinstance(value, str) else value
    items = [items] if isinstance(items, (int, float)) and not isinstance(items, bool) else items
    try:
        numbers = [float(v) for v in items if v != ""]
        if not all(x.is_integer() for x in numbers):
            raise ValueError(value)
    except (TypeError, ValueError):
        raise ConfigError(f"measure_every: cannot read {value!r} as steps (e.g. 10000, or 5000,10000)") from None
    periods = {int(x) for x in numbers}
    if any(p < 0 for p in periods):
        raise ConfigError(f"measure_every: periods must be >= 0 steps (0 = never), got {value!r}")
    return tuple(sorted(periods - {0}))


def validate(cfg: TD3Config) -> TD3Config:
    """Reject values that make no sense, naming the field."""
    if cfg.method not in METHODS:
        raise ConfigError(f"method: unknown method {cfg.method!r}; choose one of {', '.join(METHODS)}")
    non_negative = ["total_steps", "start_steps", "checkpoint_every"]
    positive = [
        "eval_every",
        "eval_episodes",
        "batch_size",
        "buffer_size",
        "value_states",
        "true_value_rollouts",
        "true_value_horizon",
    ]
    for name in non_negative:
        if getattr(cfg, name) < 0:
            raise ConfigError(f"{name}: must be >= 0, got {getattr(cfg, name)}")
    for name in positive:
        if getattr(cfg, name) < 1:
            raise ConfigError(f"{name}: must be >= 1, got {getattr(cfg, name)}")
    if not (0.0 < cfg.tau <= 1.0):
        raise ConfigError(f"tau: must be in (0, 1], got {cfg.tau}")
    if cfg.policy_delay < 1:
        raise ConfigError(f"policy_delay: must be >= 1, got {cfg.policy_delay}")
    if not (0.0 <= cfg.discount < 1.0):
        raise ConfigError(f"discount: must be in [0, 1), got {cfg.discount}")
    for name in ["policy_noise", "noise_clip", "expl_noise", "critic_weight_decay"]:
        if getattr(cfg, name) < 0:
            raise ConfigError(f"{name}: must be >= 0, got {getattr(cfg, name)}")
    for name in ["actor_lr", "critic_lr", "divergence_bound"]:
        v = getattr(cfg, name)
        if not (v > 0 and math.isfinite(v)):
            raise ConfigError(f"{name}: must be a positive number, got {v}")
    if not isinstance(cfg.measure_every, tuple) or any(p < 1 for p in cfg.measure_every):
        raise ConfigError(f"measure_every: a tuple of periods >= 1 step, got {cfg.measure_every!r}")
    if any(h < 1 for h in cfg.hidden):
        raise ConfigError(f"hidden: widths must be >= 1, got {list(cfg.hidden)}")
    if not (0 <= cfg.critic_action_layer < len(cfg.hidden)):
        raise ConfigError(f"critic_action_layer: must be in [0, {len(cfg.hidden) - 1}], got {cfg.critic_action_layer}")
    if cfg.precision not in PRECISIONS:
        raise ConfigError(f"precision: must be one of {', '.join(PRECISIONS)}, got {cfg.precision!r}")
    return cfg


def seed_spec(seeds: list[int]) -> str:
    """[0, 1, 2, 5] -> '0-2,5': a group's seeds in file names, logs and --seeds (parse_seeds reads it back)."""
    out, start = [], None
    for i, s in enumerate(seeds):
        if start is None:
            start = s
        if i + 1 == len(seeds) or seeds[i + 1] != s + 1:
            out.append(str(start) if s == start else f"{start}-{s}")
            start = None
    return ",".join(out)


def parse_seeds(spec: str) -> list[int]:
    """'0-9' / '0,3,5-7' -> sorted distinct seeds, or ConfigError naming --seeds."""
    seeds = []
    try:
        for part in spec.replace(" ", "").split(","):
            lo, _, hi = part.partition("-")
            a, b = int(lo), int(hi) if hi else int(lo)
            if a < 0 or b < a:
                raise ValueError(part)
            seeds += range(a, b + 1)
    except ValueError:
        raise ConfigError(f"seeds: cannot read {spec!r}; write e.g. 0-9 or 0,3,5-7") from None
    if len(set(seeds)) != len(seeds):
        raise ConfigError(f"seeds: {spec!r} names a seed twice")
    return sorted(seeds)


def read_config_file(path: str | Path) -> dict[str, Any]:
    """A YAML or JSON mapping of TD3Config field names."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ConfigError(f"config: cannot read config file {str(path)!r}: {e.strerror}") from None
    try:
        if path.suffix == ".json":
            data = json.loads(text)
        else:
            import yaml

            data = yaml.safe_load(text)
    except Exception as e:  # noqa: BLE001 - any parse error is reported with the path
        raise ConfigError(f"config: cannot parse config file {str(path)!r}: {e}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"config: config file {str(path)!r} must hold a mapping of hyper-parameters")
    return {str(k).replace("-", "_"): v for k, v in data.items()}


def resolve(method: str = "td3", overrides: dict[str, Any] | None = None) -> TD3Config:
    """The task's protocol defaults, the method's preset, then the overrides (file or command line), validated."""
    overrides = dict(overrides or {})
    method = overrides.pop("method", method)
    if method not in METHODS:
        raise ConfigError(f"method: unknown method {method!r}; choose one of {', '.join(METHODS)}")
    env_id = str(overrides.get("env_id") or FIELDS["env_id"].default)
    values: dict[str, Any] = {"method": method, **task_defaults(env_id), **METHODS[method]}
    for name, value in overrides.items():
        if name not in FIELDS:
            raise ConfigError(f"{name}: unknown hyper-parameter")
        if value is not None:
            values[name] = _coerce(name, value)
    return validate(TD3Config(**values))


def presets() -> dict[str, dict[str, Any]]:
    """Every method's fully resolved hyper-parameters (for the workflow's run de-duplication)."""
    return {m: resolve(m).to_dict() for m in METHODS}


def field_docs() -> dict[str, str]:
    """The one-line docstring under each TD3Config field (used as command-line help)."""
    import ast
    import inspect

    body = ast.parse(inspect.getsource(TD3Config)).body[0].body
    docs = {}
    for node, nxt in zip(body, body[1:]):
        if isinstance(node, ast.AnnAssign) and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant):
            docs[node.target.id] = nxt.value.value
    return docs
