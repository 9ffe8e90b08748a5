"""The ``humanoid-teachers`` preset is MO-MPO's own step (issue 58, point 1): the task's bound moves the policy's
update, and the trust regions bound the KL from a lagged policy, unlike the SAC-step preset it is built on."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.logger import configure

from mompo_sb3 import MOMPO
from mompo_sb3.presets import PRESETS

ENV = "mompo/point_mass-origin-v0"
#: the presets' networks, smaller: the mechanism is what is tested, not the widths
SMALL = {
    "buffer_size": 2000,
    "learning_starts": 300,
    "batch_size": 32,
    "policy_kwargs": {
        "net_arch": {"pi": [32, 32], "qf": [32]},
        "critic_encoder": {"width": 32, "blocks": 1, "expansion": 2, "action_input": "encoder"},
    },
    "compile": "none",
}


def filled(preset: str, **kwargs) -> MOMPO:
    """A model of ``preset`` whose replay buffer holds 300 transitions of uniform actions (no update yet)."""
    model = MOMPO.preset(preset, "MlpPolicy", ENV, seed=0, **{**SMALL, **kwargs})
    model.learn(300)
    assert model._n_updates == 0
    return model


def twin(model: MOMPO, preset: str, **kwargs) -> MOMPO:
    """A model of ``preset`` with ``kwargs`` changed, and ``model``'s weights, replay buffer and normaliser."""
    other = MOMPO.preset(preset, "MlpPolicy", ENV, seed=0, **{**SMALL, **kwargs})
    other.policy.load_state_dict(model.policy.state_dict())
    other.replay_buffer = copy.deepcopy(model.replay_buffer)
    other.num_timesteps = model.num_timesteps
    other.set_logger(configure(None, [""]))
    return other


def train(model: MOMPO, updates: int) -> dict[str, th.Tensor]:
    """``updates`` gradient steps on batches drawn from a fixed seed; the actor's parameters after them."""
    np.random.seed(1)
    th.manual_seed(1)
    model.train(gradient_steps=updates, batch_size=32)
    return {name: p.detach().clone() for name, p in model.actor.named_parameters()}


def max_difference(a: dict[str, th.Tensor], b: dict[str, th.Tensor]) -> float:
    return max(float((a[k] - b[k]).abs().max()) for k in a)


def test_the_task_bound_changes_the_update_of_humanoid_teachers():
    """Three updates from the same weights and batches with epsilon_task 0.01 and 2.0 (from a small temperature,
    so that the task's E-step KL lies between the two): the task's temperature follows its bound, up with one and
    down with the other, and through the E-step weights and the pathwise term's 1/eta moves the policy. (In
    SACWithTeachers, the former SAC-step preset's class, the task's step is in reward units and has no bound.)"""
    preset = "humanoid-teachers"
    base = filled(preset, epsilon=0.01, init_temperature=1e-3, n_action_samples=8)
    loose = twin(base, preset, epsilon=2.0, init_temperature=1e-3, n_action_samples=8)
    tight_actor, loose_actor = train(base, 3), train(loose, 3)
    temperatures = tuple(float(m.policy.duals.temperatures()[0].detach()) for m in (base, loose))
    assert temperatures[0] != pytest.approx(temperatures[1], rel=1e-6), temperatures
    difference = max_difference(tight_actor, loose_actor)
    assert difference > 1e-6, f"{preset}: epsilon_task did not change the policy's update ({difference})"


def kl_after_updates(model: MOMPO, updates: int) -> tuple[float, float]:
    np.random.seed(2)
    th.manual_seed(2)
    model.train(gradient_steps=updates, batch_size=32)
    values = model.logger.name_to_value
    return values["train/kl_mean"], values["train/kl_stddev"]


def test_the_trust_regions_of_humanoid_teachers_measure_a_lagged_policy():
    """After the first (Polyak) target update the policy differs from its target, and the trust regions' KLs
    are non-zero; measured from the sampling (current) policy instead, they are 0 exactly: they bound nothing."""
    model = filled("humanoid-teachers")
    assert PRESETS["humanoid-teachers"].kwargs["trust_region_policy"] == "target"
    kl_mean, kl_stddev = kl_after_updates(model, 5)
    assert kl_mean > 0 and kl_stddev > 0, (kl_mean, kl_stddev)
    assert kl_mean < model.epsilon_mean and kl_stddev < model.epsilon_stddev, (kl_mean, kl_stddev)
    unbounded = filled("humanoid-teachers", trust_region_policy="sampling")
    assert kl_after_updates(unbounded, 5) == (0.0, 0.0)


def test_an_unknown_trust_region_policy_is_named():
    with pytest.raises(ValueError, match=r"trust_region_policy must be one of \('sampling', 'target'\), got 'lagged'"):
        MOMPO("MlpPolicy", "Pendulum-v1", trust_region_policy="lagged")


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"epsilon": 2.5}, r"epsilon of objective 'task' is 2.5; allowed: 0 < epsilon < log\(N\) = 2.079 \(N = 8"),
        ({"teachers": {"x": "point_mass-line-x"}, "teacher_epsilon": 3.0}, r"'x' is 3.0; allowed: .*log\(N\) = 2.079"),
        ({"teachers": {"x": "point_mass-line-x"}, "teacher_objective": "kl"}, r"teacher_objective.*'kl'"),
        ({"teachers": {"stand": "humanoid-stand"}}, r"observation"),
    ],
)
def test_bad_input_is_named_before_training(overrides, message):
    """On the figures' agent: a bound out of range for its 8 samples, an unknown objective form, or a teacher of
    other spaces (the humanoid stand teacher on point_mass) stop at construction, naming the value."""
    with pytest.raises(ValueError, match=message):
        MOMPO.preset("humanoid-teachers", "MlpPolicy", ENV, seed=0, **{**SMALL, **overrides})
