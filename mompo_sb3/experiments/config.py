"""Declarative experiment configs: one :class:`Figure` per figure of the paper.

A figure is a list of :class:`Setting` (one curve or row each: env, agent, teachers and their
bounds), a grid over which every setting is expanded (KL bounds, env knobs such as the reward
sparsity, agent keywords), a number of seeds and a :class:`Budget` per scale (``"small"``: what
runs on a 2-core machine; ``"paper"``: the paper's, for a cluster). :func:`expand` turns a figure
into its trials, and :func:`validate` checks everything a trial needs (env ids and their keywords,
agent keywords, teacher files and their spaces) before any trial starts.

Grid keys:

| key | what it sets |
|---|---|
| ``epsilon_task`` | the task reward's KL bound (MOMPO's ``epsilon``) |
| ``teacher_epsilon`` | every teacher's bound (a float, or ``"learned"``); settings without teachers are not expanded over it |
| ``env.NAME`` | the env keyword ``NAME`` (e.g. ``env.stand_margin``: the reward sparsity knobs) |
| ``env`` | several env keywords at once, each value a mapping (e.g. a panel's sparsity: ``{"stand_margin": 0, "upright_margin": 0}``) |
| ``agent.NAME`` | the agent keyword ``NAME`` (e.g. ``agent.n_steps``) |
"""

from __future__ import annotations

import dataclasses
import inspect
import itertools
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from mompo_sb3.experiments.errors import ConfigError
from mompo_sb3.experiments.teachers import build_teacher

if TYPE_CHECKING:
    from mompo_sb3.mompo import MOMPO

ALGOS = ("mompo", "sac")
GRID_KEYS = ("epsilon_task", "teacher_epsilon", "env", "env.NAME", "agent.NAME")


@dataclass(frozen=True)
class Switch:
    """A :class:`mompo_sb3.SwitchingTeacher`: ``below`` where ``obs[feature_index] < threshold``, else ``above``."""

    feature_index: int
    threshold: float
    below: str
    above: str


@dataclass(frozen=True)
class TeacherSpec:
    """One teacher objective.

    :param name: the objective's name (``train/<name>/...`` logs, result columns).
    :param source: a shipped teacher's name (``mompo_teachers.available()``), a path to an SB3 zip,
        or ``"factory:NAME"`` (a teacher built for the experiment, :data:`mompo_sb3.experiments.teachers.TEACHER_FACTORIES`).
    :param switch: instead of ``source``, two teachers switched on an observation feature.
    :param stddev_scale: multiply the teacher's stddev per action dimension (:meth:`mompo_sb3.Teacher.with_stddev_scale`).
    """

    name: str
    source: str | None = None
    switch: Switch | None = None
    stddev_scale: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if (self.source is None) == (self.switch is None):
            raise ConfigError(f"teacher {self.name!r}: give exactly one of source= and switch=")


@dataclass(frozen=True)
class Setting:
    """One curve (or row) of a figure.

    :param label: its name in the results and the legend.
    :param algo: ``"mompo"`` or ``"sac"`` (SB3's SAC, a baseline row).
    :param preset: a MOMPO preset (``mompo_sb3.PRESETS``); its env options apply to ``env_id``.
    :param agent: keyword arguments of the agent (over the preset's).
    :param epsilon_task: the task reward's KL bound (MOMPO only).
    :param teacher_epsilon: the teachers' bound(s): a float, one per teacher, or ``"learned"``.
    :param seeds: at most this many of the scale's seeds (``None``: all of them), for a reference row that one
        seed shows well enough.
    :param grid_keys: the figure's grid keys this setting is expanded over (``None``: all); the others keep the
        setting's own values (a reference row at one bound).
    """

    label: str
    env_id: str
    algo: str = "mompo"
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    preset: str | None = None
    agent: Mapping[str, Any] = field(default_factory=dict)
    epsilon_task: float = 0.1
    teachers: tuple[TeacherSpec, ...] = ()
    teacher_epsilon: float | tuple[float, ...] | str = 0.1
    seeds: int | None = None
    grid_keys: tuple[str, ...] | None = None


BUDGET_KEYS = ("steps", "eval_every", "eval_episodes", "seeds", "checkpoint_every")


@dataclass(frozen=True)
class Budget:
    """How long each trial trains and how often it is evaluated (env steps are control steps).

    ``checkpoint_every``: control steps between a trial's checkpoints (model, replay buffer, rows so
    far), from which a killed trial resumes when it is run again; 0: none (a killed trial starts over).
    """

    steps: int
    eval_every: int
    eval_episodes: int = 10
    seeds: int = 10
    checkpoint_every: int = 0


@dataclass(frozen=True)
class Figure:
    """One figure of the paper (or of the user): settings x grid x seeds, at named scales."""

    name: str
    title: str
    paper: str  # where in the paper, and what it claims
    settings: tuple[Setting, ...]
    scales: Mapping[str, Budget]
    grid: Mapping[str, Sequence[Any]] = field(default_factory=dict)
    measures: tuple[str, ...] = ()  # extra per-trial measures (mompo_sb3.experiments.trial.MEASURES)
    metric: str = "return_mean"  # what the curves show
    threshold: float | None = None  # report where each variant's mean curve first reaches it


@dataclass(frozen=True)
class Trial:
    """One seed of one expanded setting: what a Ray Tune trial trains."""

    figure: str
    scale: str
    setting: Setting
    variant: str  # the setting's label plus its grid values, e.g. "teachers|teacher_epsilon=0.1"
    grid_values: Mapping[str, Any]
    seed: int
    budget: Budget
    measures: tuple[str, ...]

    @property
    def trial_id(self) -> str:
        return f"{slug(self.variant)}__s{self.seed}"

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Trial:
        s = dict(data["setting"])
        teachers = tuple(
            TeacherSpec(
                t["name"],
                t["source"],
                Switch(**t["switch"]) if t["switch"] else None,
                tuple(t["stddev_scale"]) if t.get("stddev_scale") else None,
            )  # fmt: skip
            for t in s["teachers"]
        )
        eps = s["teacher_epsilon"]
        s.update(teachers=teachers, teacher_epsilon=tuple(eps) if isinstance(eps, list) else eps)
        if s.get("grid_keys") is not None:
            s["grid_keys"] = tuple(s["grid_keys"])
        return cls(
            figure=data["figure"],
            scale=data["scale"],
            setting=Setting(**s),
            variant=data["variant"],
            grid_values=dict(data["grid_values"]),
            seed=int(data["seed"]),
            budget=Budget(**data["budget"]),
            measures=tuple(data["measures"]),
        )


def grid_label(key: str, value: Any) -> str:
    """A grid value in a variant's name: ``key=value``, or for a mapping (``env``) ``name=value,...``."""
    if isinstance(value, Mapping):
        return ",".join(f"{k}={v}" for k, v in value.items())
    return f"{key}={value}"


def slug(text: str) -> str:
    """A file-name-safe form of a variant name."""
    return re.sub(r"[^A-Za-z0-9_.=-]+", "_", text).strip("_")


def apply_grid_value(setting: Setting, key: str, value: Any) -> Setting:
    """``setting`` with one grid key set; an unknown key raises :class:`ConfigError` listing the allowed forms."""
    if key == "epsilon_task":
        return dataclasses.replace(setting, epsilon_task=float(value))
    if key == "teacher_epsilon":
        return dataclasses.replace(setting, teacher_epsilon=value)
    if key == "env":
        if value is None:  # the key's form only
            return setting
        if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
            raise ConfigError(f"grid key 'env': each value must map env keywords to values, got {value!r}")
        return dataclasses.replace(setting, env_kwargs={**setting.env_kwargs, **value})
    if key.startswith("env.") and len(key) > 4:
        return dataclasses.replace(setting, env_kwargs={**setting.env_kwargs, key[4:]: value})
    if key.startswith("agent.") and len(key) > 6:
        return dataclasses.replace(setting, agent={**setting.agent, key[6:]: value})
    raise ConfigError(f"unknown grid key {key!r}; allowed: {', '.join(GRID_KEYS)}")


def expand(
    figure: Figure,
    scale: str,
    seeds: int | None = None,
    grid: Mapping[str, Sequence[Any]] | None = None,
    budget: Mapping[str, int] | None = None,
    settings: Sequence[str] | None = None,
) -> list[Trial]:
    """Every trial of ``figure`` at ``scale``: settings x grid x seeds.

    ``seeds``, ``grid`` (values of the figure's own grid keys) and ``budget`` (``steps``, ``eval_every``,
    ``eval_episodes``, ``checkpoint_every``) override the figure's; ``settings`` (labels) keeps only those settings.
    """
    if scale not in figure.scales:
        raise ConfigError(f"figure {figure.name!r} has no scale {scale!r}; its scales: {sorted(figure.scales)}")
    the_budget = figure.scales[scale]
    changes = dict(budget or {})
    if seeds is not None:
        changes["seeds"] = seeds
    for key, value in changes.items():
        if key not in BUDGET_KEYS:
            raise ConfigError(f"unknown budget key {key!r}; allowed: {', '.join(BUDGET_KEYS)}")
        if value is None:
            continue
        least = 0 if key == "checkpoint_every" else 1
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise ConfigError(f"budget {key} must be an integer >= {least}, got {value!r}")
        the_budget = dataclasses.replace(the_budget, **{key: value})
    budget_ = the_budget
    the_grid = dict(figure.grid)
    for key, values in (grid or {}).items():
        if key not in the_grid:
            raise ConfigError(f"figure {figure.name!r} has no grid key {key!r}; its grid keys: {sorted(the_grid) or 'none'}")
        the_grid[key] = values
    for key, values in the_grid.items():
        apply_grid_value(figure.settings[0], key, None)  # the key's form
        if isinstance(values, str | bytes) or not isinstance(values, Sequence) or len(values) == 0:
            raise ConfigError(f"grid key {key!r}: expected a non-empty list of values, got {values!r}")
    chosen = figure.settings
    if settings is not None:
        labels = [s.label for s in figure.settings]
        unknown = [label for label in settings if label not in labels]
        if unknown or not settings:
            raise ConfigError(f"figure {figure.name!r} has no setting {unknown[0] if unknown else '(none given)'!r}; "
                              f"its settings: {labels}")  # fmt: skip
        chosen = tuple(s for s in figure.settings if s.label in settings)
    trials, variants = [], set()
    for setting in chosen:
        keys = [k for k in the_grid if not (k == "teacher_epsilon" and not setting.teachers)]
        keys = [k for k in keys if not (k == "epsilon_task" and setting.algo == "sac")]
        keys = [k for k in keys if setting.grid_keys is None or k in setting.grid_keys]
        for values in itertools.product(*(the_grid[k] for k in keys)):
            expanded = setting
            for key, value in zip(keys, values, strict=True):
                expanded = apply_grid_value(expanded, key, value)
            grid_values = dict(zip(keys, values, strict=True))
            variant = "|".join([setting.label, *(grid_label(k, v) for k, v in grid_values.items())])
            if variant in variants:
                raise ConfigError(f"figure {figure.name!r}: two settings expand to the same variant {variant!r}")
            variants.add(variant)
            for seed in range(budget_.seeds if setting.seeds is None else min(setting.seeds, budget_.seeds)):
                trials.append(Trial(figure.name, scale, expanded, variant, grid_values, seed, budget_, figure.measures))
    # seed-major: every setting's seed 0, then seed 1, ...: a sweep stopped early is balanced across settings
    return sorted(trials, key=lambda t: t.seed)


def _keywords(func: Any) -> tuple[set[str], bool]:
    params = inspect.signature(func).parameters
    return set(params), any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())


def _env_keywords(env_id: str) -> set[str]:
    import gymnasium as gym

    import mompo_envs  # noqa: F401  (registers the ids)

    if env_id not in gym.registry:
        known = sorted(k for k in gym.registry if k.startswith("mompo/"))
        raise ConfigError(f"unknown env id {env_id!r}; the suite's ids: {known}")
    spec = gym.registry[env_id]
    entry = spec.entry_point
    if isinstance(entry, str):
        module, _, name = entry.partition(":")
        import importlib

        entry = getattr(importlib.import_module(module), name)
    names: set[str] = set()
    for klass in getattr(entry, "__mro__", [entry]):
        init = getattr(klass, "__init__", None)
        if init is None or init is object.__init__:
            continue
        found, _ = _keywords(init)
        names |= found - {"self", "kwargs", "args"}
        names |= set(getattr(klass, "_extra_kwargs", ()))
    return names


def agent_class(setting: Setting) -> type[MOMPO]:
    """The class of a setting's agent other than SB3's SAC: its preset's (MOMPO or SACWithTeachers), else MOMPO."""
    if setting.preset is not None:
        from mompo_sb3.presets import get_preset

        return get_preset(setting.preset).algorithm_class()
    from mompo_sb3.mompo import MOMPO

    return MOMPO


def validate(trials: Sequence[Trial], check_teachers: bool = True) -> None:
    """Every check that can fail before training: env ids and keywords, agent keywords, presets, teachers.

    Raises :class:`ConfigError` naming the value and what is allowed.
    """
    from mompo_sb3.presets import PRESETS, RETIRED_PRESETS

    seen: set[str] = set()
    for trial in trials:
        s = trial.setting
        if trial.variant in seen:
            continue
        seen.add(trial.variant)
        if s.algo not in ALGOS:
            raise ConfigError(f"setting {s.label!r}: algo {s.algo!r} is not one of {ALGOS}")
        env_names = _env_keywords(s.env_id)
        unknown = sorted(set(s.env_kwargs) - env_names)
        if unknown:
            raise ConfigError(
                f"setting {s.label!r}: env {s.env_id!r} has no keyword(s) {unknown}; it takes {sorted(env_names)}"
            )
        if s.preset is not None and s.preset not in PRESETS and s.preset not in RETIRED_PRESETS:
            raise ConfigError(f"setting {s.label!r}: unknown preset {s.preset!r}; known: {sorted(PRESETS)}")
        if s.algo == "sac":
            from stable_baselines3 import SAC

            agent_names, _ = _keywords(SAC.__init__)
            if s.teachers or s.preset:
                raise ConfigError(f"setting {s.label!r}: SAC takes no teachers and no MOMPO preset")
        else:
            agent_names, _ = _keywords(agent_class(s))
        unknown = sorted(set(s.agent) - agent_names)
        if unknown:
            name = s.algo if s.algo == "sac" else agent_class(s).__name__
            raise ConfigError(f"setting {s.label!r}: {name} has no keyword(s) {unknown}")
        eps = s.teacher_epsilon
        if isinstance(eps, str):
            if eps != "learned":
                raise ConfigError(f"setting {s.label!r}: teacher_epsilon {eps!r}: a number, one per teacher, or 'learned'")
        elif isinstance(eps, tuple | list) and len(eps) != len(s.teachers):
            raise ConfigError(f"setting {s.label!r}: {len(eps)} teacher bounds for {len(s.teachers)} teachers")
        if check_teachers and s.teachers:
            _check_teachers(s)


def _check_teachers(setting: Setting) -> None:
    import gymnasium as gym

    env = gym.make(setting.env_id, **setting.env_kwargs)
    try:
        for spec in setting.teachers:
            try:
                teacher = build_teacher(spec, cache_dir=None)
                teacher.check_spaces(env.observation_space, env.action_space, name=spec.name)
            except Exception as err:  # a missing or corrupt file, a space mismatch: name the teacher
                raise ConfigError(f"setting {setting.label!r}: teacher {spec.name!r}: {err}") from err
    finally:
        env.close()
