"""The paper's figures as experiment configs (``python -m mompo_sb3.experiments list``).

Two scales each: ``small`` runs on a 2-core machine (the budgets RESULTS.md reports), ``paper``
is the paper's protocol (10 seeds, longer budgets) for a cluster (``--address``). The humanoid
figures use the ``humanoid-teachers`` preset (MO-MPO's own step: every objective through its E-step and bound,
trust regions against the target policy; docs/humanoid.md) and the shipped humanoid teachers; the stand figure
adds one reference row of the SAC-step preset with the teacher, labelled as such.
"""

from __future__ import annotations

import dataclasses

from mompo_sb3.experiments.config import Budget, ConfigError, Figure, Setting, Switch, TeacherSpec
from mompo_sb3.runtime import FAST_OPTIONS

POINT_MASS_AGENT = {
    "train_freq": 1,
    "learning_starts": 1000,
    "target_update_period": 100,
    "policy_kwargs": {"net_arch": {"pi": [64, 64], "qf": [128, 128]}, "v_min": 0.0, "v_max": 100.0},
    # bf16 target/critic and the compiled update: 1.5x faster here (15.2 -> 9.9 ms per update, point_mass with two
    # teachers, 1 thread), no measurable effect on point_mass-origin's learning curve (docs/benchmarks.md)
    **FAST_OPTIONS,
}
LINE_TEACHERS = (TeacherSpec("line_x", "point_mass-line-x"), TeacherSpec("line_y", "point_mass-line-y"))
#: the same teachers made indifferent off their own axis (stddev x10 there): each constrains only its own force
AXIS_TEACHERS = (
    TeacherSpec("line_x", "point_mass-line-x", stddev_scale=(1.0, 10.0)),
    TeacherSpec("line_y", "point_mass-line-y", stddev_scale=(10.0, 1.0)),
)
STAND = TeacherSpec("stand", "humanoid-stand")
WALK = TeacherSpec("walk", "humanoid-walk-upright-terminating")
#: head height (flat observation index 21) below 1.0 m: the stand teacher; above: the walk teacher.
STAND_THEN_WALK = TeacherSpec(
    "stand_walk",
    switch=Switch(feature_index=21, threshold=1.0, below="humanoid-stand", above="humanoid-walk-upright-terminating"),
)
#: The humanoid figures' agent: MO-MPO's own step (every objective, the task's included, through its E-step with
#: its own bound; the M-step's trust regions against the Polyak target policy) on the networks that learn the
#: humanoid here; 8 samples of the policy per state.
HUMANOID_PRESET = "humanoid-teachers"
HUMANOID_AGENT: dict = {}
#: what a humanoid setting with teachers adds: the paper's KL form of the teacher objective (the preset's own since
#: the stand figure's probes; written out so that the figures' trials say it)
HUMANOID_TEACHER_AGENT: dict = {"teacher_objective": "log_ratio"}
#: The reference of the stand figure: SACWithTeachers' preset (the task's step SAC's, the teacher's MO-MPO's weighted
#: fit), with the humanoid agent's 8 samples.
HYBRID_PRESET = "humanoid-sac"
#: Humanoid trials run for hours (~1,000 s per 50k control steps per 1-thread trial on 2 cores): each checkpoints
#: at every evaluation, and a killed one resumes from there when run again.
HUMANOID_SCALES = {
    "small": Budget(steps=300_000, eval_every=25_000, eval_episodes=10, seeds=3, checkpoint_every=25_000),
    "paper": Budget(steps=5_000_000, eval_every=100_000, eval_episodes=10, seeds=10, checkpoint_every=100_000),
}
#: the walk figures' scales: 500k control steps at the small scale (walking takes longer than standing)
WALK_SCALES = {**HUMANOID_SCALES, "small": dataclasses.replace(HUMANOID_SCALES["small"], steps=500_000)}
#: the walk figures' two panels: walk_margin 1.0 (dm_control's dense speed reward) and 0.0 (sparse); the figures
#: with it share their no-teacher trials (run once: mompo_sb3.experiments.trial.find_same_trial)
WALK_SPARSITY = {"env.walk_margin": [1.0, 0.0]}
#: the stand-based figures' two panels: dm_control's dense reward, and the sparse one (no margins: 0 until standing)
DENSE = {"stand_margin": 0.35, "upright_margin": 1.9}
SPARSE = {"stand_margin": 0.0, "upright_margin": 0.0}
SPARSITY = {"env": [DENSE, SPARSE]}


def _humanoid(label: str, env_id: str, **kwargs) -> Setting:
    """A humanoid figure's setting: :data:`HUMANOID_PRESET` with :data:`HUMANOID_AGENT` (the same update in every one),
    and :data:`HUMANOID_TEACHER_AGENT` where it has teachers."""
    agent = {**HUMANOID_AGENT, **(HUMANOID_TEACHER_AGENT if kwargs.get("teachers") else {})}
    return Setting(label, env_id, preset=HUMANOID_PRESET, agent=agent, **kwargs)


FIGURES: dict[str, Figure] = {}


def _add(figure: Figure) -> None:
    FIGURES[figure.name] = figure


def _with_and_without_line_teachers(agent: dict, preset: str | None = None) -> tuple[Setting, Setting]:
    """point_mass origin without teachers, and with the two shipped line teachers at epsilon_teacher = 0.1."""
    env_id = "mompo/point_mass-origin-v0"
    return (
        Setting("no teachers", env_id, preset=preset, agent=agent),
        Setting("two line teachers", env_id, preset=preset, agent=agent, teachers=LINE_TEACHERS, teacher_epsilon=0.1),
    )


_add(
    Figure(
        name="point_mass-teachers-speedup",
        title="point_mass origin: teachers speed up learning",
        paper="Point mass domain, learning-curve figure: target (0, 0), no teachers vs the x = 0 and y = 0 "
        "teachers both active with epsilon_teacher = 0.1 (5 seeds); the teachers speed up learning.",
        settings=(
            *_with_and_without_line_teachers(POINT_MASS_AGENT),
            # the same teachers with the composition figure's small task bound (the paper's figure shows two teacher
            # curves without naming what differs between them)
            Setting(
                "two line teachers, epsilon_task 0.01",
                "mompo/point_mass-origin-v0",
                agent=POINT_MASS_AGENT,
                teachers=LINE_TEACHERS,
                teacher_epsilon=0.1,
                epsilon_task=0.01,
            ),
            Setting("SAC", "mompo/point_mass-origin-v0", algo="sac", agent={"learning_starts": 1000}),
            Setting(
                "two line teachers, off-axis stddev x10",
                "mompo/point_mass-origin-v0",
                agent=POINT_MASS_AGENT,
                teachers=AXIS_TEACHERS,
                teacher_epsilon=0.1,
            ),
        ),
        scales={
            "small": Budget(steps=16_000, eval_every=1_000, eval_episodes=5, seeds=10),
            "paper": Budget(steps=200_000, eval_every=5_000, eval_episodes=10, seeds=10),
        },
        threshold=800.0,
    )
)
#: The small-budget-sac preset (SACWithTeachers since 0.3) at point_mass's budget: updates from 1k steps on, one per
#: agent step.
PRESET_POINT_MASS_AGENT = {"n_action_samples": 8, "learning_starts": 1000, "train_freq": 1}
_add(
    Figure(
        name="point_mass-preset-teachers",
        title="point_mass origin: the small-budget-sac preset with and without the line teachers",
        paper="Not a figure of the paper: the point_mass-teachers-speedup comparison on the preset that trained the "
        "humanoid teachers (its scalar critics, SAC's task step and learned entropy; the teachers keep MO-MPO's "
        "E-step and fit over 8 samples), at point_mass's budget. Since 0.3 the preset builds SACWithTeachers; the "
        "committed results are of MOMPO's former SAC task step.",
        settings=_with_and_without_line_teachers(PRESET_POINT_MASS_AGENT, preset="small-budget-sac"),
        scales={
            "small": Budget(steps=16_000, eval_every=1_000, eval_episodes=5, seeds=5),
            "paper": Budget(steps=200_000, eval_every=5_000, eval_episodes=10, seeds=10),
        },
        threshold=800.0,
    )
)
_add(
    Figure(
        name="point_mass-composition",
        title="point_mass origin: composing the x = 0 and y = 0 teachers with a tiny task bound",
        paper="Point mass domain, composed-trajectory figure: both teachers with equal epsilon and a very small "
        "epsilon_task; 'in all cases the point mass moving towards x = y = 0'.",
        settings=(
            Setting(
                "composed",
                "mompo/point_mass-origin-v0",
                agent=POINT_MASS_AGENT,
                epsilon_task=0.01,
                teachers=LINE_TEACHERS,
                teacher_epsilon=0.1,
            ),
            Setting(
                "composed, off-axis stddev x10",
                "mompo/point_mass-origin-v0",
                agent=POINT_MASS_AGENT,
                epsilon_task=0.01,
                teachers=AXIS_TEACHERS,
                teacher_epsilon=0.1,
            ),
            # the paper's objective form, -KL(pi || pi_T) per action (docs/algorithm.md, 6b), beside the default
            Setting(
                "composed, log_ratio",
                "mompo/point_mass-origin-v0",
                agent={**POINT_MASS_AGENT, "teacher_objective": "log_ratio"},
                epsilon_task=0.01,
                teachers=LINE_TEACHERS,
                teacher_epsilon=0.1,
            ),
        ),
        scales={
            "small": Budget(steps=12_000, eval_every=2_000, eval_episodes=6, seeds=10),
            "paper": Budget(steps=100_000, eval_every=10_000, eval_episodes=10, seeds=10),
        },
        measures=("final_distance", "teacher_kl"),
        metric="final_distance_median",
    )
)
_add(
    Figure(
        name="point_mass-learned-epsilon",
        title="point_mass line x = 0: agent-chosen bounds for a helpful and a misleading teacher",
        paper="Agents choosing teachers (section 'Humanoid domain, agents choosing teachers', and the method's "
        "learned epsilon_teacher(o)), on point_mass: the misleading teacher's bound should fall below the helpful one's.",
        settings=(
            Setting(
                "learned bounds",
                "mompo/point_mass-line-x-v0",
                agent=POINT_MASS_AGENT,
                teachers=(
                    TeacherSpec("helpful", "point_mass-line-x"),
                    TeacherSpec("misleading", "factory:point_mass-push-right"),
                ),
                teacher_epsilon="learned",
            ),  # fmt: skip
        ),
        scales={
            "small": Budget(steps=20_000, eval_every=2_000, eval_episodes=5, seeds=5),
            "paper": Budget(steps=100_000, eval_every=5_000, eval_episodes=10, seeds=10),
        },
        measures=("learned_epsilon",),
    )
)
_add(
    Figure(
        name="point_mass-negative-bound",
        title="point_mass origin: a negative bound moves the agent away from a teacher",
        paper="Discussion ('negative values of epsilon_teacher(o) can be specified to disallow certain configurations') "
        "and the method's epsilon_teacher < 0: a penalty away from the teacher.",
        settings=(
            Setting("no teacher", "mompo/point_mass-origin-v0", agent=POINT_MASS_AGENT),
            Setting(
                "x = 0 teacher",
                "mompo/point_mass-origin-v0",
                agent=POINT_MASS_AGENT,
                teachers=(TeacherSpec("line_x", "point_mass-line-x"),),
                teacher_epsilon=0.1,
            ),  # fmt: skip
        ),
        grid={"teacher_epsilon": [0.1, -0.1]},
        scales={
            "small": Budget(steps=12_000, eval_every=2_000, eval_episodes=5, seeds=5),
            "paper": Budget(steps=100_000, eval_every=10_000, eval_episodes=10, seeds=10),
        },
        measures=("teacher_kl", "final_distance"),
    )
)


def _teacher_vs_none(name: str, title: str, paper: str, env_id: str, teacher: TeacherSpec, label: str, grid: dict,
                     reference: bool = False, scales: dict | None = None) -> Figure:  # fmt: skip
    """A humanoid figure of the paper's usual shape: no teacher against one teacher, over a grid of bounds and sparsity;
    with ``reference`` also the SAC-step preset with the teacher at 0.1 (one seed), labelled as the hybrid."""
    settings: tuple[Setting, ...] = (_humanoid("no teacher", env_id), _humanoid(label, env_id, teachers=(teacher,)))
    if reference:
        hybrid = Setting(f"hybrid (SAC task step), {label} 0.1", env_id, preset=HYBRID_PRESET,
                         agent={"n_action_samples": 8}, teachers=(teacher,), teacher_epsilon=0.1, seeds=1,
                         grid_keys=tuple(k for k in grid if k != "teacher_epsilon"))  # fmt: skip
        settings = (*settings, hybrid)
    return Figure(
        name=name,
        title=title,
        paper=paper,
        settings=settings,
        grid={**grid, "teacher_epsilon": [0.01, 0.1, 1.0]},
        scales=scales or HUMANOID_SCALES,
    )


_add(
    _teacher_vs_none(
        "humanoid-stand-stand-teacher",
        "humanoid stand with a stand teacher, by reward sparsity",
        "Humanoid domain, using a stand teacher (stand-stand figure): 10 seeds, epsilon_task = 0.1, "
        "epsilon_teacher in colours, panels of reward sparsity (stand_margin, upright_margin = 0: sparse).",
        "mompo/humanoid-stand-v0",
        STAND,
        "stand teacher",
        SPARSITY,
        reference=True,
    )
)
_add(
    _teacher_vs_none(
        "humanoid-walk-stand-teacher",
        "humanoid walk with a stand teacher, by reward sparsity",
        "Humanoid domain, using a stand teacher (walk-stand figure): teachers speed up early learning, "
        "with a possible later crossover; panels of the walk reward's sparsity (walk_margin 0: sparse).",
        "mompo/humanoid-walk-v0",
        STAND,
        "stand teacher",
        WALK_SPARSITY,
        scales=WALK_SCALES,
    )
)
_add(
    _teacher_vs_none(
        "humanoid-walk-switching",
        "humanoid walk with the stand/walk teacher switched on head height",
        "Humanoid domain, using stand and walk teachers (walk-mix figure): one teacher, the stand teacher "
        "below a head-height threshold and the walk teacher above; sparsity of walk_margin.",
        "mompo/humanoid-walk-v0",
        STAND_THEN_WALK,
        "stand/walk teacher",
        WALK_SPARSITY,
        scales=WALK_SCALES,
    )
)
#: the small-budget recipe of the humanoid-stand probes (docs/humanoid.md): the preset with lr 3e-4 and n-step 3,
#: and looser exploration settings (stddev bound 2e-4, initial stddev 0.3, action-penalty bound 0.02: no
#: saturated joints at the same return; docs/results/humanoid-stand/summary.md)
HUMANOID_RECIPE = {
    "learning_rate": 3e-4,
    "n_steps": 3,
    "epsilon_stddev": 2e-4,
    "action_penalty_epsilon": 0.02,
    "policy_kwargs": {"init_std": 0.3},
}
_add(
    Figure(
        name="humanoid-stand-from-scratch",
        title="humanoid stand from scratch: MOMPO's small-budget preset against SB3's SAC",
        paper="Not a figure of the paper: the reference for learning the humanoid on a small budget (issue 8). "
        "MOMPO's small-budget recipe against SB3's SAC with its defaults and with the paper's network sizes, same "
        "env steps.",
        settings=(
            Setting("MOMPO small-budget", "mompo/humanoid-stand-v0", preset="small-budget", agent=HUMANOID_RECIPE),
            # SAC's update (SACWithTeachers) on the same networks and budget
            Setting("SACWithTeachers small-budget-sac", "mompo/humanoid-stand-v0", preset="small-budget-sac"),
            Setting("SAC (SB3 defaults)", "mompo/humanoid-stand-v0", algo="sac"),
            # SAC at MOMPO's update budget (action repeat 2, one update per 2 agent steps): what fits in 2 hours
            # here (SB3's defaults, one update per control step, take ~4x as many updates: ~6 hours for 1M steps)
            Setting(
                "SAC (same update budget)",
                "mompo/humanoid-stand-v0",
                algo="sac",
                env_kwargs={"action_repeat": 2},
                agent={"train_freq": 2, "gradient_steps": 1, "learning_starts": 5000},
            ),
            Setting(
                "SAC (paper network sizes)",
                "mompo/humanoid-stand-v0",
                algo="sac",
                agent={"policy_kwargs": {"net_arch": {"pi": [256, 256, 256], "qf": [512, 512, 256]}}},
            ),
        ),
        scales={
            "small": Budget(steps=1_000_000, eval_every=50_000, eval_episodes=10, seeds=3, checkpoint_every=50_000),
            "paper": Budget(steps=1_000_000, eval_every=50_000, eval_episodes=10, seeds=10, checkpoint_every=50_000),
        },
    )
)
SPARSE_WALK = {"stand_margin": 0.0, "upright_margin": 0.0, "walk_margin": 0.0}
_add(
    Figure(
        name="humanoid-walk-learned-epsilon",
        title="humanoid walk (sparse): agent-chosen teacher bounds",
        paper="Humanoid domain, agents choosing teachers: learned epsilon_teacher,i(o) (blue) against the handcrafted "
        "switching teacher (green) and no teachers (black), sparse upright, stand and walk rewards.",
        settings=(
            _humanoid("no teachers", "mompo/humanoid-walk-v0", env_kwargs=SPARSE_WALK),
            _humanoid(
                "handcrafted switching",
                "mompo/humanoid-walk-v0",
                env_kwargs=SPARSE_WALK,
                teachers=(STAND_THEN_WALK,),
                teacher_epsilon=0.1,
            ),
            _humanoid(
                "agent-chosen bounds",
                "mompo/humanoid-walk-v0",
                env_kwargs=SPARSE_WALK,
                teachers=(STAND, WALK),
                teacher_epsilon="learned",
            ),
        ),
        scales=WALK_SCALES,
        measures=("learned_epsilon",),
    )
)


def get_figure(name: str) -> Figure:
    if name not in FIGURES:
        raise ConfigError(f"unknown figure {name!r}; known figures: {sorted(FIGURES)}")
    return FIGURES[name]
