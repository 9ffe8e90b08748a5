"""Agent-chosen teacher bounds (the paper's "agent control over the influence of teachers").

Task: point_mass, reach the line x = 0. Two teachers: the shipped x = 0 teacher (helpful) and
a misleading one that always pushes toward the wall at x = +0.29. With
``teacher_epsilon="learned"`` the policy outputs a per-state bound epsilon_i(o) for each
teacher; its learning signal is the task critic's value of the combined improved distribution
(docs/teachers.md). The misleading teacher's bound should fall well below the helpful one's.

    python examples/learned_epsilon_point_mass.py --steps 20000 --seeds 2

Writes ``--out``/epsilons.csv, epsilons.png and summary.md.
"""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy

import mompo_envs  # noqa: F401
import mompo_teachers
from mompo_sb3 import MOMPO, cli
from mompo_sb3.experiments.teachers import make_push_right_teacher

SMALL_NETS = dict(net_arch=dict(pi=[64, 64], qf=[128, 128]))


@dataclasses.dataclass
class Args:
    steps: int = 20_000  # env steps per seed
    seeds: int = 2
    epsilon_max: float = 1.0  # learned bounds lie in [0, epsilon_max]
    record_every: int = 1000  # env steps between epsilon records
    out: Path = Path("outputs/learned_epsilon")
    threads: int = 2


def parse_args(argv: list[str] | None = None) -> Args:
    return cli.parse_args(Args, __doc__, argv)


class EpsilonRecorder(BaseCallback):
    """Mean learned bound of each teacher over a fixed set of probe states."""

    def __init__(self, probe: np.ndarray, every: int, seed: int, rows: list) -> None:
        super().__init__()
        self.probe, self.every, self.seed, self.rows = probe, every, seed, rows

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            eps = self.model.teacher_epsilons(self.probe).mean(axis=0)
            self.rows.append(
                {"seed": self.seed, "step": self.num_timesteps, "helpful": float(eps[0]), "misleading": float(eps[1])}
            )
        return True


def main() -> None:
    args = parse_args()
    th.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=True)
    env_id = "mompo/point_mass-line-x-v0"
    misleading = make_push_right_teacher(args.out / "misleading_teacher.zip")  # mean (+0.8, 0): into the wall
    teachers = {"helpful": mompo_teachers.path("point_mass-line-x"), "misleading": misleading}
    probe = np.random.default_rng(0).uniform(-0.29, 0.29, (256, 4)).astype(np.float32)
    probe[:, 2:] = 0.0
    rows, finals = [], []
    for seed in range(args.seeds):
        model = MOMPO("MlpPolicy", env_id, seed=seed, teachers=teachers, teacher_epsilon="learned",
                      train_freq=1, policy_kwargs={**SMALL_NETS, "v_min": 0.0, "v_max": 100.0,
                                                   "epsilon_max": args.epsilon_max})  # fmt: skip
        model.learn(args.steps, callback=EpsilonRecorder(probe, args.record_every, seed, rows), progress_bar=True)
        ret, ret_std = evaluate_policy(model, gym.make(env_id), n_eval_episodes=5)
        eps = model.teacher_epsilons(probe).mean(axis=0)
        finals.append(
            {"seed": seed, "helpful": float(eps[0]), "misleading": float(eps[1]), "return": ret, "return_std": ret_std}
        )
        print(f"seed {seed}: epsilon helpful {eps[0]:.3f}, misleading {eps[1]:.3f}; return {ret:.1f} +- {ret_std:.1f}")
    with open(args.out / "epsilons.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["seed", "step", "helpful", "misleading"])
        writer.writeheader()
        writer.writerows(rows)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for seed in range(args.seeds):
        steps = [r["step"] for r in rows if r["seed"] == seed]
        ax.plot(steps, [r["helpful"] for r in rows if r["seed"] == seed], color="tab:green", alpha=0.8,
                label="helpful (x = 0 teacher)" if seed == 0 else None)  # fmt: skip
        ax.plot(steps, [r["misleading"] for r in rows if r["seed"] == seed], color="tab:purple", alpha=0.8,
                label="misleading (pushes to x = +0.29)" if seed == 0 else None)  # fmt: skip
    ax.set_xlabel("environment steps")
    ax.set_ylabel("learned epsilon (mean over probe states)")
    ax.set_ylim(0, args.epsilon_max)
    ax.set_title("point_mass line x = 0: agent-chosen teacher bounds")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "epsilons.png", dpi=120)

    helpful = np.array([f["helpful"] for f in finals])
    misleading_eps = np.array([f["misleading"] for f in finals])
    lines = [
        "# Agent-chosen teacher bounds on point_mass (line x = 0)",
        "",
        f"Command: `python examples/learned_epsilon_point_mass.py --steps {args.steps} --seeds {args.seeds}`",
        "",
        "| seed | epsilon helpful | epsilon misleading | return (5 episodes) |",
        "|---|---|---|---|",
        *[
            f"| {f['seed']} | {f['helpful']:.3f} | {f['misleading']:.3f} | {f['return']:.1f} +- {f['return_std']:.1f} |"
            for f in finals
        ],
        "",
        f"Mean over seeds: helpful {helpful.mean():.3f}, misleading {misleading_eps.mean():.3f} "
        f"(ratio {misleading_eps.mean() / max(helpful.mean(), 1e-9):.2f}); bounds lie in [0, {args.epsilon_max}], "
        f"start at {args.epsilon_max / 2}.",
        "",
        "![epsilons](epsilons.png)",
    ]
    (args.out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
