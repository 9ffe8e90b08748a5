"""Two critics evaluated one after the other (``CriticEnsemble``, as MOMPO does) against one batched pass.

The batched pass stacks the members' weights and runs the first layer as one matrix product over the
concatenated weights and the later ones as ``baddbmm``: half the kernel launches. This measures
whether it pays on this CPU for the small-budget-sac preset's critics (two ReLU MLPs 256x256 over
humanoid dimensions, batch 256): forward and backward, under the preset's bf16 autocast and in
fp32, paired rounds, ratio batched / loop (below 1: the batched pass is faster).

    python benchmarks/investigations/ensemble_batching.py --threads 2
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time
from pathlib import Path

import torch as th
import torch.nn.functional as F
from torch import nn

from mompo_sb3 import cli
from mompo_sb3.policies import CriticEnsemble, DistributionalCritic

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from update_speed import ACT_DIM, OBS_DIM  # noqa: E402  (humanoid dimensions, as the update benchmarks use)


def batched_forward(ensemble: CriticEnsemble, features: th.Tensor, actions: th.Tensor) -> th.Tensor:
    """The ensemble's output ([..., C * R, A], member-major) from one batched pass over its members' weights."""
    inputs = th.cat([features, actions.clamp(-1.0, 1.0)], dim=-1)
    leading = inputs.shape[:-1]
    inputs = inputs.reshape(-1, inputs.shape[-1])
    members = [member for member in ensemble.members if isinstance(member, DistributionalCritic)]
    layers = [[*member.torso, member.logits] for member in members]
    hidden: th.Tensor | None = None
    for index, module in enumerate(layers[0]):
        if isinstance(module, nn.LayerNorm):  # each member's own affine: [C, 1, H]
            assert hidden is not None
            weight = th.stack([member[index].weight for member in layers]).unsqueeze(1)
            bias = th.stack([member[index].bias for member in layers]).unsqueeze(1)
            hidden = F.layer_norm(hidden, module.normalized_shape, eps=module.eps) * weight + bias
        elif not isinstance(module, nn.Linear):  # activations
            hidden = module(hidden)
        elif hidden is None:  # the same input for every member: one product with the concatenated weights
            weight = th.cat([member[index].weight for member in layers], dim=0)
            bias = th.cat([member[index].bias for member in layers], dim=0)
            hidden = F.linear(inputs, weight, bias).view(inputs.shape[0], len(members), -1).transpose(0, 1)
        else:  # [C, M, in] @ [C, in, out]
            weight = th.stack([member[index].weight for member in layers]).transpose(1, 2)
            bias = th.stack([member[index].bias for member in layers]).unsqueeze(1)
            hidden = th.baddbmm(bias, hidden, weight)
    assert hidden is not None
    first = members[0]
    return hidden.transpose(0, 1).reshape(*leading, len(members) * int(first.n_heads), int(first.n_atoms))


@dataclasses.dataclass
class Args:
    threads: int = 2
    rounds: int = 5
    steps: int = dataclasses.field(default=100, metadata={"help": "forward-backward passes per round"})


def _time(fn, ensemble, features, actions, steps: int, bf16: bool) -> float:
    start = time.perf_counter()
    for _ in range(steps):
        with th.autocast("cpu", th.bfloat16, enabled=bf16):
            out = fn(ensemble, features, actions)
        out.float().square().mean().backward()
    return 1000 * (time.perf_counter() - start) / steps


def main() -> None:
    args = cli.parse_args(Args, __doc__)
    th.set_num_threads(args.threads)
    th.manual_seed(0)
    ensemble = CriticEnsemble([DistributionalCritic(OBS_DIM, ACT_DIM, [256, 256], 1, 1, torso="relu") for _ in range(2)])
    features, actions = th.randn(256, OBS_DIM), th.randn(256, ACT_DIM)
    difference = (ensemble(features, actions) - batched_forward(ensemble, features, actions)).abs().max().item()
    print(f"threads={args.threads} batch=256, 2 ReLU critics 256x256; max |batched - loop| in fp32: {difference:.2e}")
    loop = CriticEnsemble.forward
    for bf16 in (True, False):
        for fn in (loop, batched_forward):
            _time(fn, ensemble, features, actions, 20, bf16)  # warm-up
        loops, batches, ratios = [], [], []
        for _ in range(args.rounds):
            loops.append(_time(loop, ensemble, features, actions, args.steps, bf16))
            batches.append(_time(batched_forward, ensemble, features, actions, args.steps, bf16))
            ratios.append(batches[-1] / loops[-1])
        print(f"{'bf16 autocast' if bf16 else 'fp32':<14} loop {statistics.median(loops):6.2f} ms  batched "
              f"{statistics.median(batches):6.2f} ms  ratio {statistics.median(ratios):.2f}x "
              f"[{min(ratios):.2f}, {max(ratios):.2f}] (forward + backward)")  # fmt: skip


if __name__ == "__main__":
    main()
