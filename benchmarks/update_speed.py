"""Time one MOMPO gradient update against one SB3 SAC gradient update, same process.

Humanoid dimensions (obs 67, act 21), batch 256, the paper's networks: policy (256, 256, 256)
and critic (512, 512, 256) for both. MOMPO: N = 20 action samples, 51 atoms, the task
objective plus two value objectives (the action penalty and a frozen Gaussian "teacher"
with the policy's architecture, as the teacher objectives of the paper). SAC: its defaults
(two critics, automatic entropy). Both sample from a replay buffer filled with random
transitions. Each MOMPO round is paired with a SAC round just before it; the ratio reported is
the median of the paired ratios (with their range), the times the medians of the rounds.
``--allocator default`` leaves glibc's malloc settings alone (for SAC and MOMPO).

    python benchmarks/update_speed.py                  # fp32, bf16 target, + bf16 critic, + compiled update
    python benchmarks/update_speed.py --rounds 9 --updates 20 --variants bf16-all --verbose
    python benchmarks/update_speed.py --variants small-budget small-budget-fp32 --target-ms 12

``small-budget`` is ``MOMPO.preset("small-budget", ...)`` (docs/humanoid.md): its own networks
(state-encoding residual critic, 101 atoms on [0, 200]) with the same objectives;
``small-budget-fp32`` the same networks without the bf16/compiled options; ``small-budget-n10``
(10 action samples), ``small-budget-expansion2`` (residual blocks 256 -> 512 -> 256) and
``small-budget-lean`` (both) and ``small-budget-b128`` (batch 128) are cheaper variants whose learning
is not measured; ``small-budget-reparam`` adds the pathwise task term (``reparam_weight=1``).
``sac-style`` is humanoid run 23's configuration (scalar critics, two MLP members of 256x256, the
task's step from the pathwise term alone, learned entropy in the step and the target; no action
penalty), ``sac-style-n4`` the same with 4 action samples; ``sac-networks`` is run 25's (run 23's with
ReLU torsos and SAC's actor heads), ``small-budget-sac`` the preset of that name, run 26's (that with the
current policy's 2 samples as the bootstrap: SAC's update inside MOMPO). The presets' bf16 options are
``"auto"`` (bf16 where the CPU has it natively: AVX512-BF16 or AMX; the header says which);
``small-budget-sac-bf16`` forces bf16 on, ``small-budget-sac-fp32-compiled`` off, ``small-budget-sac-fp32``
off and eager.
``small-budget-simba-narrow-one-critic``, ``-b128`` and ``-pi128`` are that preset with one critic, a batch of 128 or a
128x128 actor (cheaper candidates; ``-b128`` learning: humanoid run 51); ``-bf16`` and ``-b128-bf16`` run its critics'
passes in bfloat16 (``bf16_critic``, ``bf16_target``), which pays only on a CPU with native bf16.
Any variant's name with ``-torch-relu`` appended is that variant with torch's own ReLU modules in place of
``mompo_sb3.policies.ReLU`` (the baseline of that change: under ``compile="update"`` torch's ReLU lets the
partitioner save bool masks, whose Inductor CPU kernels are slow), e.g. ``--variants small-budget-simba-narrow
small-budget-simba-narrow-torch-relu``.
``--no-teacher`` drops the frozen teacher (the objectives of learning from scratch). ``--sac-networks sb3``
pairs with SB3's SAC at its default sizes (256x256 actor and critics, the ``small-budget-sac`` preset's own)
in place of the paper's.
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC

from mompo_sb3 import MOMPO, SACWithTeachers, ValueObjective, cli, runtime
from mompo_sb3.losses import gaussian_log_prob
from mompo_sb3.policies import GaussianActor
from mompo_sb3.presets import PRESETS
from mompo_sb3.runtime import SPEED_VARIANTS, native_bf16, tune_allocator

sys.path.insert(0, str(Path(__file__).resolve().parent / "investigations"))
from torch_relu import use_torch_relu  # noqa: E402  (the -torch-relu variants' baseline)
from update_speed_variants import run_variants  # noqa: E402  (the finished investigations' variants)

OBS_DIM, ACT_DIM = 67, 21


class ShapeEnv(gym.Env):
    """An env with humanoid-shaped spaces and no dynamics (only its spaces are used)."""

    observation_space = spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (ACT_DIM,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


class FrozenGaussianObjective(ValueObjective):
    """Q(s, a) = log N(a; mu(s), sigma(s)) of a frozen random network (a stand-in teacher)."""

    def __init__(self, name: str = "teacher", epsilon: float = 0.1) -> None:
        super().__init__(name, epsilon)
        self.net = GaussianActor(OBS_DIM, ACT_DIM, [256, 256, 256], 0.5, 1e-6).requires_grad_(False)

    def q_values(self, observations, actions):
        mean, stddev = self.net(observations)
        return gaussian_log_prob(actions, mean, stddev)


def fill(model, n: int, rng: np.random.Generator) -> None:
    buffer = model.replay_buffer
    obs = rng.standard_normal((n + 1, OBS_DIM)).astype(np.float32)
    actions = rng.uniform(-1, 1, (n, ACT_DIM)).astype(np.float32)
    rewards = rng.uniform(0, 1, n).astype(np.float32)
    for i in range(n):
        buffer.add(obs[i : i + 1], obs[i + 1 : i + 2], actions[i : i + 1], rewards[i : i + 1], np.zeros(1), [{}])
    model._logger = None
    from stable_baselines3.common.logger import configure

    model.set_logger(configure(None, []))


def time_updates(model, updates: int) -> float:
    start = time.perf_counter()
    model.train(gradient_steps=updates, batch_size=model.batch_size)
    return (time.perf_counter() - start) / updates


@dataclasses.dataclass
class Args:
    threads: int = 2
    updates: int = dataclasses.field(default=20, metadata={"help": "updates per timing round"})
    rounds: int = 7
    target: float = dataclasses.field(default=0.75, metadata={"help": "target ratio MOMPO / SAC"})
    allocator: str = dataclasses.field(
        default="tuned",
        metadata={
            "choices": ["tuned", "default"],
            "help": (
                "tuned: mompo_sb3.runtime.tune_allocator() before anything (SAC benefits too); default: glibc's defaults for both"
            ),
        },
    )
    verbose: bool = dataclasses.field(default=False, metadata={"help": "print every round's time"})
    variants: list[str] | None = dataclasses.field(
        default=None, metadata={"help": "MOMPO variants (default: the paper's four)"}
    )
    target_ms: float | None = dataclasses.field(default=None, metadata={"help": "also report each variant against this ms"})
    teacher: bool = dataclasses.field(
        default=True,
        metadata={
            "help": "the frozen Gaussian teacher objective (--no-teacher: the task and the action penalty only, as learning from scratch)"
        },
    )
    sac_networks: str = dataclasses.field(
        default="paper",
        metadata={
            "choices": ["paper", "sb3"],
            "help": (
                "the SAC baseline's networks: the paper's sizes (policy 256x3, critics 512-512-256) or SB3's defaults "
                "(256x256 for both: the small-budget-sac preset's own sizes)"
            ),
        },
    )


def build_variant(name: str, env, common: dict, presets: dict, settings: dict):
    """A variant's model: ``humanoid-sac`` is its preset (SACWithTeachers); the other presets' and the
    investigations' keywords go over ``MOMPO.preset("small-budget")``; the speed settings over MOMPO's defaults."""
    if name == "humanoid-sac":
        return SACWithTeachers.preset("humanoid-sac", "MlpPolicy", env, **common)
    if name in presets:
        kwargs = {**common, **presets[name]}
        kwargs["policy_kwargs"] = {"v_min": 0.0, "v_max": 200.0, **kwargs.get("policy_kwargs", {})}
        return MOMPO.preset("small-budget", "MlpPolicy", env, **kwargs)
    return MOMPO("MlpPolicy", env, **common, **settings[name])


#: Appended to a variant's name: that variant with torch's ReLU modules (see the module docstring).
TORCH_RELU = "-torch-relu"


def main() -> None:
    args = cli.parse_args(Args, __doc__)
    th.set_num_threads(args.threads)
    runtime.configure(tune_allocator=args.allocator == "tuned")  # the models' set-up applies it (or not)
    if args.allocator == "tuned":
        tune_allocator()
    rng = np.random.default_rng(0)
    env = ShapeEnv()
    net_arch = (
        dict(pi=[256, 256, 256], qf=[512, 512, 256]) if args.sac_networks == "paper" else dict(pi=[256, 256], qf=[256, 256])
    )
    sac = SAC("MlpPolicy", env, batch_size=256, buffer_size=20_000, policy_kwargs=dict(net_arch=net_arch), seed=0)
    settings = {**SPEED_VARIANTS, "bf16-target-eager": dict(bf16="target", compile="none")}
    presets = {
        # the presets' own updates, over "small-budget" as every named variant is built (their keys replace its own)
        "humanoid-teachers": dict(PRESETS["humanoid-teachers"].kwargs),
        "humanoid-sac": dict(PRESETS["humanoid-sac"].kwargs),
        **run_variants(),  # the finished investigations' (benchmarks/investigations/update_speed_variants.py)
    }
    names = args.variants or ["fp32", "bf16-target", "bf16-all", "bf16-all-compiled"]
    base = {name: name.removesuffix(TORCH_RELU) for name in names}
    unknown = {name for name in names if base[name] not in settings and base[name] not in presets}
    if unknown:
        raise SystemExit(
            f"unknown variants {sorted(unknown)}; choose from {sorted([*settings, *presets])} (each also with {TORCH_RELU!r})"
        )
    objectives = [FrozenGaussianObjective()] if args.teacher else []
    common = dict(buffer_size=20_000, value_objectives=objectives, n_steps=1, seed=0)
    variants = {name: build_variant(base[name], env, common, presets, settings) for name in names}
    for name, model in variants.items():
        if name.endswith(TORCH_RELU):
            use_torch_relu(model.policy)
    for model in (sac, *variants.values()):
        fill(model, 5000, rng)
        time_updates(model, 5)  # warm-up (and compilation)
    # Each MOMPO timing is paired with a SAC timing just before it: the machine's speed drifts
    # (a VM: +-30% between rounds here), and the ratio within a pair is much steadier than either.
    sac_times, times, ratios = [], {name: [] for name in variants}, {name: [] for name in variants}
    for _ in range(args.rounds):
        for name, model in variants.items():
            sac_times.append(time_updates(sac, args.updates))
            times[name].append(time_updates(model, args.updates))
            ratios[name].append(times[name][-1] / sac_times[-1])
    if args.verbose:
        print(f"{'SAC':<18}", " ".join(f"{1000 * v:5.1f}" for v in sac_times))
        for name, values in times.items():
            print(f"{name:<18}", " ".join(f"{1000 * v:5.1f}" for v in values))
    print(
        f"allocator={args.allocator} threads={args.threads} batch=256 (b128: 128) N: MOMPO 20, presets their own (small-budget-sac 2, n10/lean 10) obs={OBS_DIM} act={ACT_DIM} "
        f"objectives: task + action penalty{' + a frozen Gaussian teacher' if args.teacher else ''}; "
        f"SAC networks: {args.sac_networks} {net_arch}; CPU {th.backends.cpu.get_cpu_capability()}, "
        f"native bf16: {'yes' if native_bf16('cpu') else 'no (bf16 emulated)'} "
        f"({args.rounds} rounds x {args.updates} updates; ms: median; ratio: median of paired ratios [min, max])"
    )
    print(f"{'update':<28}{'ms/update':>10}{'ratio vs SAC':>14}")
    print(f"{'SAC':<28}{1000 * statistics.median(sac_times):>10.1f}{1.0:>13.2f}x")
    for name in variants:
        ratio = statistics.median(ratios[name])
        mark = "ok" if ratio <= args.target else f"above target {args.target}x"
        spread = f"[{min(ratios[name]):.2f}, {max(ratios[name]):.2f}]"
        ms = 1000 * statistics.median(times[name])
        if args.target_ms is not None:
            mark += f"; {ms:.1f} ms {'<=' if ms <= args.target_ms else '>'} {args.target_ms:g} ms target"
        label = f"{'SACWithTeachers' if isinstance(variants[name], SACWithTeachers) else 'MOMPO'} {name}"
        print(f"{label:<28}{ms:>10.1f}{ratio:>13.2f}x {spread:>13}  {mark}")


if __name__ == "__main__":
    main()
