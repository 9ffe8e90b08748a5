"""The teacher objective's two per-action forms, and squashed teachers for any learner."""

from __future__ import annotations

import pytest
import torch as th
from helpers import SMALL, small_model

from mompo_sb3 import MOMPO, Teacher
from mompo_sb3.losses import temperature_dual


def _batch_of(model, steps: int = 200):
    model.learn(steps)  # fills the buffer (and trains a little)
    return model.replay_buffer.sample(64, env=model._vec_normalize_env)


@pytest.fixture(scope="module")
def student_and_itself(tmp_path_factory):
    """A trained model and a teacher made from its own saved policy, with its target policy synced to it."""
    folder = tmp_path_factory.mktemp("self_teacher")
    model = small_model(seed=0, n_action_samples=16)
    data = _batch_of(model)
    model.policy.actor_target.load_state_dict(model.policy.actor.state_dict())
    model.save(folder / "me")
    return model, Teacher.load(folder / "me.zip"), data, folder


@pytest.mark.parametrize("form", ["log_prob", "log_ratio"])
def test_a_student_equal_to_its_teacher_gets_no_push_from_the_log_ratio(student_and_itself, form):
    """With the teacher equal to the sampling policy, log_ratio's Q is 0 for every sampled action (the E-step's
    target is the policy itself: KL 0, uniform weights); log_prob's still prefers the central samples."""
    model, teacher, data, _ = student_and_itself
    learner = MOMPO("MlpPolicy", "Pendulum-v1", seed=0, **{**SMALL, "n_action_samples": 16},
                    teachers={"me": teacher}, teacher_objective=form)  # fmt: skip
    learner.policy.actor.load_state_dict(model.policy.actor.state_dict())
    learner.policy.actor_target.load_state_dict(model.policy.actor.state_dict())
    q = learner._target_pass(data).q_values[-1]  # [N, B], the teacher's row
    spread = (q - q.mean(0, keepdim=True)).abs().max()
    dual = temperature_dual(q.unsqueeze(0), th.ones(1), th.tensor([0.1]))
    if form == "log_ratio":
        assert spread < 1e-3 and float(dual.kl.max()) < 1e-6
        th.testing.assert_close(dual.weights[0], th.full_like(q, 1.0 / q.shape[0]))
    else:
        assert spread > 0.5 and float(dual.kl.max()) > 1e-3


def test_an_unknown_teacher_objective_is_named(student_and_itself):
    _, teacher, _, _ = student_and_itself
    with pytest.raises(ValueError, match=r"teacher_objective must be one of \('log_prob', 'log_ratio'\), got 'kl'"):
        small_model(seed=0, teachers={"t": teacher}, teacher_objective="kl")


def test_a_wide_squashed_teacher_does_not_prefer_saturated_actions_for_any_learner(tmp_path):
    """The teacher: SAC-style squashed Gaussian, mean 0 and stddev e^1 before the tanh everywhere (indifferent).
    Its density of a clipped action with the tanh's log-Jacobian would peak at the bounds; the objective takes it
    before the tanh for squashed and unsquashed learners alike, so the central action scores highest."""
    squash = dict(net_arch=dict(pi=[16], qf=[16]), squash_actions=True, actor_heads="sac")
    wide = small_model(seed=0, policy_kwargs=squash, action_penalty_epsilon=None)
    with th.no_grad():
        actor = wide.policy.actor
        actor.mean_head.weight.zero_()
        actor.mean_head.bias.zero_()
        actor.stddev_head.weight.zero_()
        actor.stddev_head.bias.fill_(1.0)
    wide.save(tmp_path / "wide")
    teacher = Teacher.load(tmp_path / "wide.zip")
    assert teacher.squashed
    obs = th.randn(8, 3, generator=th.Generator().manual_seed(0))
    actions = th.tensor([0.0, 0.5, 0.99, 0.999999, 1.5]).reshape(5, 1, 1).expand(5, 8, 1)  # normalised units
    jacobian_density = teacher.log_prob(obs, actions.clamp(-1, 1), pre_tanh=False)
    assert bool((jacobian_density[3] > jacobian_density[0]).all())  # the bias the objective must not have
    for policy_kwargs in (dict(net_arch=dict(pi=[16], qf=[16])), squash):
        learner = small_model(seed=1, policy_kwargs=policy_kwargs, action_penalty_epsilon=None, teachers={"w": teacher})
        q = learner.value_objectives[0].q_values(obs, actions)  # [5, 8]
        assert bool((q[0] > q[2]).all() and (q[2] > q[3]).all() and (q[0] > q[4]).all()), q[:, 0]
