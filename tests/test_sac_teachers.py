"""``SACWithTeachers``: SB3's SAC update, and MO-MPO's teacher objectives beside it."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.logger import configure

from mompo_sb3 import MOMPO, SACWithTeachers, Teacher

#: SB3's SAC parameter names -> SACWithTeachers' (the same networks, named by MOMPO's policy)
NAMES = {
    "actor.latent_pi.0": "actor.encoder.0",
    "actor.latent_pi.2": "actor.encoder.2",
    "actor.mu": "actor.mean_head",
    "actor.log_std": "actor.stddev_head",
    **{
        f"{net}.qf{i}.{layer}": f"{net}.members.{i}.{'logits' if layer == 4 else f'torso.{layer}'}"
        for net in ("critic", "critic_target")
        for i in (0, 1)
        for layer in (0, 2, 4)
    },
}


def ours_name(sb3_name: str) -> str:
    module, _, kind = sb3_name.rpartition(".")
    return f"{NAMES[module]}.{kind}"


def twin_models(**kwargs):
    """SB3's SAC and SACWithTeachers on Pendulum with the same weights and the same filled replay buffer; actor and
    critics on plain SGD, so that a parameter's change is its gradient (Adam's first steps are the gradients' signs,
    which float rounding flips where a gradient is ~0)."""
    common = dict(learning_starts=300, batch_size=64, buffer_size=1000, seed=0, learning_rate=1e-2,
                  policy_kwargs={"optimizer_class": th.optim.SGD, "optimizer_kwargs": {}}, **kwargs)  # fmt: skip
    sac = SAC("MlpPolicy", "Pendulum-v1", **common)
    sac.learn(300)  # the warm-up's uniform actions only: no update yet
    ours = SACWithTeachers("MlpPolicy", "Pendulum-v1", **common)
    ours.set_logger(configure(None, [""]))
    state = ours.policy.state_dict()
    for name, value in sac.policy.state_dict().items():
        state[ours_name(name)] = value.clone()
    ours.policy.load_state_dict(state)
    ours.replay_buffer = copy.deepcopy(sac.replay_buffer)
    ours.num_timesteps = sac.num_timesteps
    return sac, ours


def one_update(model, batch, seed: int) -> None:
    model.replay_buffer.sample = lambda *args, **kwargs: batch  # the same batch for both
    th.manual_seed(seed)
    model.train(gradient_steps=1, batch_size=len(batch.rewards))


@pytest.mark.parametrize("ent_coef", ["auto", 0.2])
def test_without_teachers_it_makes_sb3_sacs_update(ent_coef):
    """From the same weights, batch and seed, one gradient step of each changes every parameter (actor, critics,
    target critics, the entropy coefficient) alike, to float tolerance."""
    sac, ours = twin_models(ent_coef=ent_coef)
    np.random.seed(3)
    batch = sac.replay_buffer.sample(64)
    before = {name: value.clone() for name, value in sac.policy.state_dict().items()}
    for _ in range(3):
        one_update(sac, batch, seed=11)
        one_update(ours, batch, seed=11)
    ours_state = ours.policy.state_dict()
    for name, value in sac.policy.state_dict().items():
        change, ours_change = value - before[name], ours_state[ours_name(name)] - before[name]
        ulp = float(th.finfo(th.float32).eps * before[name].abs().max())  # float32's resolution at these values
        assert float(change.abs().max()) > 100 * ulp, f"{name} did not move"
        # the changes agree to a few float32 rounding steps of the parameters (and 0.01% of the change)
        th.testing.assert_close(ours_change, change, rtol=1e-4, atol=8 * ulp, msg=name)
    if ent_coef == "auto":
        th.testing.assert_close(ours.policy.log_entropy_coef.detach().reshape(1), sac.log_ent_coef.detach(), rtol=1e-5,
                                atol=1e-6)  # fmt: skip
        assert float(sac.log_ent_coef) != 0.0  # it moved
    assert not th.equal(sac.policy.state_dict()["actor.mu.weight"], before["actor.mu.weight"])


def test_a_teacher_pulls_the_policy_toward_it_and_its_bound_is_named(tmp_path):
    """A teacher adds its E-step and weighted fit: the temperature dual learns, the update differs from the
    teacher-free one, and save/load keeps the class and the teacher."""
    teacher_model = SACWithTeachers("MlpPolicy", "Pendulum-v1", learning_starts=64, batch_size=32, seed=1)
    teacher_model.learn(100)
    teacher_model.save(tmp_path / "teacher.zip")
    student = SACWithTeachers("MlpPolicy", "Pendulum-v1", learning_starts=64, batch_size=32, seed=0,
                              teachers={"t": Teacher.load(tmp_path / "teacher.zip")}, teacher_epsilon=0.1)  # fmt: skip
    student.learn(200)
    assert student._n_updates > 100
    values = student.logger.name_to_value
    assert values["train/t/temperature"] != pytest.approx(10.0) and np.isfinite(values["train/t/kl_q_rel"])
    assert values["train/teacher_loss"] != 0.0
    student.save(tmp_path / "student.zip")
    loaded = SACWithTeachers.load(tmp_path / "student.zip", env="Pendulum-v1")
    assert type(loaded) is SACWithTeachers and [o.name for o in loaded.value_objectives] == ["t"]
    loaded.learn(50, reset_num_timesteps=False)
    with pytest.raises(ValueError, match="fixed teacher bounds.*'learned'.*MOMPO"):
        SACWithTeachers("MlpPolicy", "Pendulum-v1", teachers={"t": tmp_path / "teacher.zip"}, teacher_epsilon="learned")
    with pytest.raises(ValueError, match="ent_coef must be 'auto'.*got -1"):
        SACWithTeachers("MlpPolicy", "Pendulum-v1", ent_coef=-1)


#: a Pendulum model saved by mompo-sb3 0.2.0's MOMPO with SAC's task step (entropy_coef="auto", task_fit=False,
#: soft_target=True; 32x32 networks, 100 steps, seed 0), and what it predicted when saved
OLD_SAC_STEP_ZIP = Path(__file__).parent / "data" / "mompo-0.2-sac-step-pendulum.zip"
OLD_SAC_STEP_PREDICTION = ([[0.5, -0.5, 0.1]], -0.0169832706451416)


def test_a_model_saved_with_mompos_former_sac_step_loads_as_sac_with_teachers():
    """MOMPO's former SAC task step (which trained the shipped humanoid teachers) is SACWithTeachers now: its zips
    load here, act as they did and train on; MOMPO.load refuses them, naming this class."""
    loaded = SACWithTeachers.load(OLD_SAC_STEP_ZIP, env="Pendulum-v1", buffer_size=1000)
    assert type(loaded) is SACWithTeachers and loaded.policy.log_entropy_coef is not None
    obs, action = OLD_SAC_STEP_PREDICTION
    assert loaded.predict(np.asarray(obs, dtype=np.float32), deterministic=True)[0][0, 0] == pytest.approx(action, abs=1e-6)
    before = loaded._n_updates
    loaded.learning_starts = 0
    loaded.learn(50, reset_num_timesteps=False)
    assert loaded._n_updates > before
    with pytest.raises(ValueError, match="saved by MOMPO with SAC's task step.*SACWithTeachers.load"):
        MOMPO.load(OLD_SAC_STEP_ZIP, env="Pendulum-v1")


@pytest.mark.slow
@pytest.mark.usefixtures("one_torch_thread")  # the threshold was checked at 1 thread
def test_learns_pendulum():
    """CI-sized learning check: SAC's defaults with 64x64 networks swing Pendulum-v1 up within 8k steps (>= -400 on
    10 seeded episodes)."""
    from mompo_teachers.train import evaluate

    model = SACWithTeachers("MlpPolicy", "Pendulum-v1", seed=0, learning_starts=500,
                            policy_kwargs={"net_arch": {"pi": [64, 64], "qf": [64, 64]}})  # fmt: skip
    model.learn(8000)
    mean_return = evaluate(model, "Pendulum-v1", episodes=10, seed=0)["return_mean"]
    assert mean_return >= -400, mean_return


def test_a_nan_reward_stops_the_update_before_any_parameter_changes():
    """A non-finite critic loss (a NaN reward in the batch) raises NonFiniteError naming it; nothing has moved."""
    from mompo_sb3 import NonFiniteError

    _, ours = twin_models()
    np.random.seed(3)
    batch = ours.replay_buffer.sample(64)
    rewards = batch.rewards.clone()
    rewards[5] = float("nan")
    before = {name: value.clone() for name, value in ours.policy.state_dict().items()}
    with pytest.raises(NonFiniteError, match="non-finite critic_loss=nan"):
        one_update(ours, batch._replace(rewards=rewards), seed=1)
    assert all(th.equal(value, before[name]) for name, value in ours.policy.state_dict().items())
