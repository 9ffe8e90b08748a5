"""Where one MOMPO gradient update's time goes, phase by phase, on humanoid dimensions.

Times the real update (``MOMPO.train``) with wall-clock timers wrapped around its parts: the replay
sample, the target pass (target critic over the B x N bootstrap pairs, compiled with the preset), the
losses' forward, the backward pass, the two gradient-norm clips, the optimizer steps and the target
update; ``other`` is the rest (the learning-rate update, zero_grad, the finite check, the dual
clamp, the statistics and the logger's record). Each phase is the median over the timed updates;
``sum`` their sum, ``update`` the median whole update measured without the timers in the same
process, alternating with the timed rounds: ``sum`` against ``update`` shows the timers' own cost.

    python benchmarks/update_phases.py --variant humanoid-teachers --threads 2
    python benchmarks/update_phases.py --variant humanoid-teachers --threads 2 --eager   # no torch.compile

A diagnostic, not a target: ``benchmarks/update_speed.py`` measures the update against SAC.
"""

from __future__ import annotations

import collections
import dataclasses
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch as th

sys.path.insert(0, str(Path(__file__).resolve().parent))
import update_speed  # noqa: E402  (its env, buffer filling and variants)

from mompo_sb3 import MOMPO, cli  # noqa: E402
from mompo_sb3.presets import PRESETS  # noqa: E402
from mompo_sb3.runtime import tune_allocator  # noqa: E402

#: the presets' updates, and the finished investigations' (as update_speed.py builds them: over "small-budget")
VARIANTS = {
    "humanoid-teachers": dict(PRESETS["humanoid-teachers"].kwargs),
    "small-budget": {},
    **update_speed.run_variants(),
}
PHASES = ("sample", "target pass", "losses forward", "backward", "clip", "optimizer steps", "target update")


@dataclasses.dataclass
class Args:
    variant: str = dataclasses.field(default="humanoid-teachers", metadata={"choices": sorted(VARIANTS)})
    threads: int = 2
    updates: int = dataclasses.field(default=30, metadata={"help": "updates per round"})
    rounds: int = 6
    eager: bool = dataclasses.field(default=False, metadata={"help": "compile='none' (bf16 options kept)"})


class Timers:
    """Wall-clock totals per phase of the update in progress."""

    def __init__(self) -> None:
        self.current: dict[str, float] = collections.defaultdict(float)
        self.on = False

    def wrap(self, name: str, fn):
        def timed(*args, **kwargs):
            if not self.on:
                return fn(*args, **kwargs)
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.current[name] += time.perf_counter() - start

        return timed


def instrument(model: MOMPO, timers: Timers):
    """Timers around the parts of ``model``'s update (instance attributes; ``torch.Tensor.backward`` and
    ``clip_grad_norm_`` process-wide, timing only while ``timers.on``). Returns a function that takes
    the two process-wide ones off again."""
    backward, clip = th.Tensor.backward, th.nn.utils.clip_grad_norm_
    buffer = model.replay_buffer
    buffer.sample = timers.wrap("sample", buffer.sample)  # type: ignore[method-assign]
    model._target_pass = timers.wrap("target pass", model._target_pass)  # type: ignore[method-assign]
    model._update_targets = timers.wrap("target update", model._update_targets)  # type: ignore[method-assign]
    functions = model._update_functions()
    model._update = functions._replace(losses=timers.wrap("losses forward", functions.losses))
    for optimizer in (model.actor.optimizer, model.critic.optimizer, model.policy.dual_optimizer):
        optimizer.step = timers.wrap("optimizer steps", optimizer.step)  # type: ignore[method-assign]
    th.Tensor.backward = timers.wrap("backward", th.Tensor.backward)  # type: ignore[method-assign]
    th.nn.utils.clip_grad_norm_ = timers.wrap("clip", th.nn.utils.clip_grad_norm_)

    def restore() -> None:
        th.Tensor.backward = backward  # type: ignore[method-assign]
        th.nn.utils.clip_grad_norm_ = clip

    return restore


def main() -> None:
    args = cli.parse_args(Args, __doc__)
    th.set_num_threads(args.threads)
    tune_allocator()
    overrides = dict(VARIANTS[args.variant])
    if args.eager:
        overrides["compile"] = "none"
    overrides["policy_kwargs"] = {"v_min": 0.0, "v_max": 200.0, **overrides.get("policy_kwargs", {})}
    model = MOMPO.preset(
        "small-budget", "MlpPolicy", update_speed.ShapeEnv(), **{**dict(buffer_size=20_000, n_steps=1, seed=0), **overrides}
    )  # fmt: skip
    update_speed.fill(model, 5000, np.random.default_rng(0))
    update_speed.time_updates(model, 10)  # warm-up (and compilation)
    timers = Timers()
    restore = instrument(model, timers)
    phases: dict[str, list[float]] = {name: [] for name in (*PHASES, "other")}
    whole: list[float] = []
    for _ in range(args.rounds):
        whole.append(update_speed.time_updates(model, args.updates))
        timers.on = True
        for _ in range(args.updates):
            timers.current.clear()
            start = time.perf_counter()
            model.train(gradient_steps=1, batch_size=model.batch_size)
            total = time.perf_counter() - start
            for name in PHASES:
                phases[name].append(timers.current.get(name, 0.0))
            phases["other"].append(total - sum(timers.current.values()))
        timers.on = False
    restore()
    mode = "eager" if args.eager else "compiled" if model.compile == "update" else "eager"
    print(f"{args.variant} ({mode}), threads={args.threads}, batch {model.batch_size}, N={model.n_action_samples}, "
          f"{args.rounds} x {args.updates} updates; ms, medians")  # fmt: skip
    medians = {name: 1000 * statistics.median(values) for name, values in phases.items()}
    for name, value in medians.items():
        print(f"  {name:<18}{value:7.2f}")
    print(f"  {'sum':<18}{sum(medians.values()):7.2f}")
    print(f"  {'update':<18}{1000 * statistics.median(whole):7.2f}  (untimed, same process)")


if __name__ == "__main__":
    main()
