"""How far a model's target critic in bfloat16 is from the same critic in fp32, against what the update needs it to tell.

On a saved MOMPO model and a replay buffer (a training run's checkpoint), the target critic evaluates a batch of
next observations with ``--samples`` actions each from the policy (the bootstrap's pairs), once in fp32 and once as
``bf16="target"`` evaluates it (``mompo_sb3.policies.low_precision_critic``, eager). It prints the mean
|bf16 - fp32| of Q against two scales of the same batch: the spread of Q over the sampled actions (what the E-step
and the policy step compare) and the mean reward (what the bootstrapped target adds to it); and the cosine between
the online critic's dQ/da at the policy's samples in fp32 and under bf16 autocast (``bf16="critic"``: the pathwise
policy step's direction). Written for humanoid runs 67-68 (the e2 and narrow presets with bf16 critics, seed 0, at
the reward floor to 400k control steps where the fp32 runs 66 and 69 had left it at 200k):

    python benchmarks/investigations/bf16_error.py --model runs/<run>/checkpoints/teacher_175000_steps.zip \\
        --buffer runs/<run>/checkpoints/teacher_replay_buffer_175000_steps.pkl
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import torch as th

from mompo_sb3 import MOMPO, cli
from mompo_sb3.policies import low_precision_critic


def bf16_error(model: MOMPO, batch_size: int = 256, samples: int = 20, seed: int = 0,
               dtype: th.dtype = th.bfloat16) -> dict[str, float]:  # fmt: skip
    """Q of the target critic over ``samples`` policy actions at ``batch_size`` next observations of the model's replay
    buffer, in fp32 and in ``dtype``: their mean and max absolute difference, and the two scales to read it against."""
    if model.replay_buffer is None or model.replay_buffer.size() < batch_size:
        size = 0 if model.replay_buffer is None else model.replay_buffer.size()
        raise ValueError(f"the model's replay buffer holds {size} transitions; batch_size={batch_size} needs that many")
    th.manual_seed(seed)
    batch = model.replay_buffer.sample(batch_size, env=None)
    policy = model.policy
    with th.no_grad():
        mean, stddev = policy.distribution(batch.next_observations)
        actions = policy.squash(mean + stddev * th.randn(samples, *mean.shape))  # [N, B, D]
        features = policy.extract_features(batch.next_observations, policy.critic_features_extractor_target)
        exact = policy.critic_values(model.critic_target.forward_samples(features, actions).float())  # [N, B, C*R]
        rounded = policy.critic_values(low_precision_critic(model.critic_target, policy.torso, dtype)(features, actions))
    error = (rounded - exact).abs()
    gradients = []  # the pathwise step's dQ/da at the policy's sample, fp32 and under bf16 autocast (bf16_critic)
    features = policy.extract_features(batch.observations, policy.critic_features_extractor).detach()
    mean, stddev = policy.distribution(batch.observations)
    action = policy.squash(mean + stddev * th.randn_like(mean)).detach()
    for low in (False, True):
        action_in = action.clone().requires_grad_(True)
        with th.autocast("cpu", dtype=dtype, enabled=low):
            q = policy.lowest_q(policy.critic(features, action_in))  # [B]
        (gradient,) = th.autograd.grad(q.sum(), action_in)
        gradients.append(gradient.float())
    cosine = th.nn.functional.cosine_similarity(gradients[0], gradients[1], dim=-1)  # [B]
    return {
        "q_mean": float(exact.mean()),
        "error_mean": float(error.mean()),
        "error_max": float(error.max()),
        "action_spread": float(exact.std(dim=0).mean()),  # std over the N actions, mean over states and heads
        "reward_mean": float(batch.rewards.mean()),
        "gradient_cosine_median": float(cosine.median()),
        "gradient_cosine_p10": float(cosine.quantile(0.1)),
        "gradient_cosine_min": float(cosine.min()),
    }


@dataclasses.dataclass
class Args:
    model: str = dataclasses.field(default="", metadata={"help": "a saved MOMPO zip (a run's checkpoint)"})
    buffer: str = dataclasses.field(default="", metadata={"help": "its replay buffer (.pkl)"})
    batch_size: int = 256
    samples: int = 20
    seed: int = 0
    threads: int = 1


def main() -> None:
    args = cli.parse_args(Args, __doc__)
    if not args.model or not args.buffer:
        raise SystemExit("give --model (a MOMPO zip) and --buffer (its replay buffer .pkl)")
    for name, path in (("--model", args.model), ("--buffer", args.buffer)):
        if not Path(path).is_file():
            raise SystemExit(f"{name} {path!r}: no such file")
    th.set_num_threads(args.threads)
    model = MOMPO.load(args.model, device="cpu")
    model.load_replay_buffer(args.buffer)
    out = bf16_error(model, args.batch_size, args.samples, args.seed)
    print(f"{args.model}: target critic over {args.samples} policy actions x {args.batch_size} replayed states")
    print(f"Q (fp32) mean {out['q_mean']:.4f}; |bf16 - fp32| mean {out['error_mean']:.5f}, max {out['error_max']:.5f}")
    print(f"against the spread of Q over the actions {out['action_spread']:.5f} "
          f"({out['error_mean'] / max(out['action_spread'], 1e-12):.1f}x) "
          f"and the mean reward {out['reward_mean']:.5f} ({out['error_mean'] / max(abs(out['reward_mean']), 1e-12):.2f}x)")  # fmt: skip
    print(
        f"the online critic's dQ/da at the policy's samples, bf16 autocast against fp32: cosine median "
        f"{out['gradient_cosine_median']:.4f}, 10th percentile {out['gradient_cosine_p10']:.4f}, "
        f"min {out['gradient_cosine_min']:.3f}"
    )


if __name__ == "__main__":
    main()
