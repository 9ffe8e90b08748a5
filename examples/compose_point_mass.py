"""Compose two teachers (go to the line x = 0, go to the line y = 0) into a policy for the origin,
as in the paper's point-mass figure: MO-MPO with one KL objective per teacher and a very small
bound for the (0, 0) task reward.

    python examples/compose_point_mass.py                     # make demo
    python examples/compose_point_mass.py --steps 12000 --seeds 5
    python examples/compose_point_mass.py --teacher-x my_line_x.zip --teacher-y my_line_y.zip

The teachers are the shipped ones (``mompo_teachers``: ``point_mass-line-x``, ``point_mass-line-y``)
unless ``--teacher-x`` / ``--teacher-y`` name SB3 zips; a file for another task or another space
is refused, naming the file and the mismatch. Writes ``--out``/trajectories.png (each teacher's
trajectories beside the composed policy's, one panel per seed), ``--out``/composed.mp4 (one
composed episode), ``--out``/results.csv, and ends with the composed policy's median final
distance to the origin, the share of episodes within the target's 0.015 m, and whether that is the
paper's picture: every episode going to x = y = 0 (here: median <= 0.03 m over all episodes and
every seed's median < 0.05 m).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th

import mompo_envs  # noqa: F401  (registers the tasks)
import mompo_teachers
from mompo_sb3 import MOMPO, Teacher, TeacherLoadError, cli
from mompo_sb3.evaluation import run_episodes
from mompo_sb3.runtime import FAST_OPTIONS

ENV_ID = "mompo/point_mass-origin-v0"
LINE_ENV_IDS = {"line_x": "mompo/point_mass-line-x-v0", "line_y": "mompo/point_mass-line-y-v0"}
#: the paper's picture, as this demo checks it
MEDIAN_TARGET, SEED_MEDIAN_TARGET = 0.03, 0.05


@dataclasses.dataclass
class Args:
    steps: int = 12_000  # env steps of training per seed
    seeds: int = 3  # independent composed policies
    task_epsilon: float = 0.01  # KL bound of the (0, 0) task reward: 10x below the teachers', they lead
    teacher_epsilon: float = 0.1  # KL bound of each teacher
    starts: int = 6  # start positions per seed, for the final distances and the trajectory plots
    batch_size: int = 256  # states per update
    learning_rate: float = 1e-4  # Adam's, policy and critic (the paper's)
    n_action_samples: int = 20  # actions sampled per state in the E-step
    teacher_x: Path | None = dataclasses.field(default=None, metadata={"help": "x = 0 teacher zip (default: shipped)"})
    teacher_y: Path | None = dataclasses.field(default=None, metadata={"help": "y = 0 teacher zip (default: shipped)"})
    fast: bool = dataclasses.field(default=True, metadata={"help": "bf16 where native and the compiled update"})
    video: bool = True
    out: Path = Path("outputs/compose_point_mass")
    threads: int = 1  # torch threads per seed (these small networks run faster on one)
    workers: int = 0  # seeds trained at once, one process of one thread each (0: all of them)


def parse_args(argv: list[str] | None = None) -> Args:
    return cli.parse_args(Args, __doc__, argv)


class DemoInputError(ValueError):
    """A teacher file the demo cannot compose (another task or another space)."""


def load_line_teacher(name: str, path: Path | None) -> tuple[Path, Teacher]:
    """The teacher for ``name`` ("line_x" or "line_y"): the shipped one, or ``path`` after its checks."""
    if path is None:
        path = mompo_teachers.path(f"point_mass-{name.replace('_', '-')}")
    flag = f"--teacher-{name[-1]}"
    try:
        teacher = Teacher.load(path)
    except (FileNotFoundError, TeacherLoadError) as err:
        raise DemoInputError(f"{flag} {path}: {err}") from None
    env = gym.make(ENV_ID)
    env.close()  # its spaces are all that is needed
    try:
        teacher.check_spaces(env.observation_space, env.action_space, name=f"{flag} {path}")
    except ValueError as err:
        raise DemoInputError(f"{err} ({ENV_ID}: observations {env.observation_space.shape}, "
                             f"actions {env.action_space.shape})") from None  # fmt: skip
    card = Path(path).with_suffix(".json")
    if card.is_file():  # the training record beside the zip says which task it learned
        trained_on = json.loads(card.read_text()).get("env_id")
        if trained_on is not None and trained_on != LINE_ENV_IDS[name]:
            raise DemoInputError(
                f"{flag} {path}: its card {card.name} says it was trained on {trained_on}; {flag} takes a teacher of "
                f"{LINE_ENV_IDS[name]}"
            )
    return Path(path), teacher


def trajectories(policy, env: gym.Env, starts: list[int]) -> list[tuple[np.ndarray, float]]:
    """Per start seed, the deterministic episode's positions [T + 1, 2] and its final distance to the origin
    (``policy``: an SB3 model or a function obs -> action; :func:`mompo_sb3.evaluation.run_episodes`)."""
    run = run_episodes(policy, env, starts, record=True)
    return [(np.asarray([o[:2] for o in states]), float(np.linalg.norm(states[-1][:2]))) for states in run.visited]


def verdict(distances: np.ndarray, seed_medians: list[float]) -> str:
    median, within = float(np.median(distances)), float(np.mean(distances <= 0.015))
    meets = median <= MEDIAN_TARGET and max(seed_medians) < SEED_MEDIAN_TARGET
    per_seed = ", ".join(f"{m:.3f}" for m in seed_medians)
    return (f"composed policy: median final distance to the origin {median:.3f} m over {distances.size} episodes "
            f"(per seed {per_seed}); {within:.0%} within the 0.015 m target: "
            + ("the paper's picture (every seed goes to x = y = 0)" if meets else
               f"NOT the paper's picture (it needs a median <= {MEDIAN_TARGET} m and every seed's < {SEED_MEDIAN_TARGET} m)"))  # fmt: skip


def train_seed(args: Args, seed: int, teacher_paths: dict[str, str], start_seeds: list[int]):
    """Train one composed policy (saved to ``OUT/composed_seed{seed}.zip``); its rows and trajectories."""
    th.set_num_threads(args.threads)
    # Seeding: MOMPO seeds torch, numpy and the env from `seed`.
    model = MOMPO(
        "MlpPolicy", ENV_ID, seed=seed, epsilon=args.task_epsilon, teachers=teacher_paths,
        teacher_epsilon=args.teacher_epsilon, train_freq=1, learning_starts=1000,
        target_update_period=100, batch_size=args.batch_size, learning_rate=args.learning_rate,
        n_action_samples=args.n_action_samples, policy_kwargs=dict(net_arch=dict(pi=[64, 64], qf=[128, 128]), v_min=0.0, v_max=100.0),
        **(FAST_OPTIONS if args.fast else {}),
    )  # fmt: skip
    model.learn(args.steps)
    model.save(args.out / f"composed_seed{seed}.zip")
    env = gym.make(ENV_ID)
    rows, paths = [], []
    for start, (path, distance) in zip(start_seeds, trajectories(model, env, start_seeds), strict=True):
        rows.append({"policy": "composed", "seed": seed, "start": start, "final_distance": distance})
        paths.append(path)
    print(f"seed {seed}: trained, median final distance {np.median([r['final_distance'] for r in rows]):.3f} m", flush=True)
    return rows, paths


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        teachers = {name: load_line_teacher(name, getattr(args, f"teacher_{name[-1]}")) for name in LINE_ENV_IDS}
    except DemoInputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    start_seeds = list(range(1000, 1000 + args.starts))
    env = gym.make(ENV_ID)
    paths = {name: str(path) for name, (path, _) in teachers.items()}
    jobs = [(args, seed, paths, start_seeds) for seed in range(args.seeds)]
    # all at once by default: on 2 cores three 1-thread seeds take ~3/4 of the time of two rounds of two
    workers = max(1, min(args.workers or args.seeds, args.seeds))
    print(f"training {args.seeds} composed policies for {args.steps} steps each, {workers} at a time", flush=True)
    started = time.time()
    if workers == 1:
        results = [train_seed(*job) for job in jobs]
    else:  # one process per seed (spawned: torch's threads do not survive a fork)
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            results = list(pool.map(train_seed, *zip(*jobs, strict=True)))
    elapsed = time.time() - started
    rows = [row for seed_rows, _ in results for row in seed_rows]
    composed = {seed: paths_of_seed for seed, (_, paths_of_seed) in enumerate(results)}

    teacher_paths = {}
    for name, (_, teacher) in teachers.items():
        teacher_paths[name] = []
        for start, (path, distance) in zip(start_seeds, trajectories(teacher.deterministic_action, env, start_seeds),
                                           strict=True):  # fmt: skip
            teacher_paths[name].append(path)
            rows.append({"policy": f"teacher_{name}", "seed": "", "start": start, "final_distance": distance})
    with open(args.out / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["policy", "seed", "start", "final_distance"])
        writer.writeheader()
        writer.writerows(rows)
    plot(args, teacher_paths, composed)
    if args.video:
        write_video(args, MOMPO.load(args.out / "composed_seed0.zip", device="cpu"), start_seeds[0])

    distances = np.array([r["final_distance"] for r in rows if r["policy"] == "composed"])
    seed_medians = [float(np.median([r["final_distance"] for r in rows if r["seed"] == s])) for s in range(args.seeds)]
    print(f"\ntraining time {elapsed:.0f} s for {args.seeds} seeds x {args.steps} steps")
    for name in LINE_ENV_IDS:
        d = np.array([r["final_distance"] for r in rows if r["policy"] == f"teacher_{name}"])
        print(f"teacher {name}: final distance to the origin {d.mean():.3f} +- {d.std():.3f} m")
    print(f"wrote {args.out / 'trajectories.png'}, {args.out / 'results.csv'}"
          + (f", {args.out / 'composed.mp4'}" if args.video else ""))  # fmt: skip
    print(verdict(distances, seed_medians))
    return 0


def plot(args: Args, teacher_paths: dict, composed: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = 2 + args.seeds
    fig, axes = plt.subplots(1, panels, figsize=(3.2 * panels, 3.4), sharex=True, sharey=True)
    titles = ["teacher: x = 0", "teacher: y = 0"] + [f"composed, seed {s}" for s in range(args.seeds)]
    sets = [teacher_paths["line_x"], teacher_paths["line_y"]] + [composed[s] for s in range(args.seeds)]
    for ax, title, paths in zip(axes, titles, sets, strict=True):
        for p in paths:
            ax.plot(p[:, 0], p[:, 1], lw=1.2)
            ax.plot(p[0, 0], p[0, 1], "o", ms=3, color="k")
        ax.plot(0, 0, "r*", ms=10)
        ax.set_title(title, fontsize=9)
        ax.set_xlim(-0.31, 0.31)
        ax.set_ylim(-0.31, 0.31)
        ax.set_aspect("equal")
        ax.axhline(0, color="0.85", lw=0.5)
        ax.axvline(0, color="0.85", lw=0.5)
    fig.suptitle(f"point_mass: composing the x = 0 and y = 0 teachers ({args.steps} steps per seed)", fontsize=10)
    fig.tight_layout()
    fig.savefig(args.out / "trajectories.png", dpi=120)
    plt.close(fig)


def write_video(args: Args, model, start: int) -> None:
    import imageio.v2 as imageio

    env = gym.wrappers.RenderCollection(gym.make(ENV_ID, render_mode="rgb_array", width=320, height=240))
    run_episodes(model, env, [start])
    frames = env.render()[1::2]  # every other control step after the reset frame: 25 frames/s
    imageio.mimwrite(args.out / "composed.mp4", frames, fps=25, macro_block_size=8)
    env.close()


if __name__ == "__main__":
    raise SystemExit(main())
