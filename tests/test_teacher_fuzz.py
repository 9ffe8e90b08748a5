"""Teacher files are untrusted input: bombs, corrupted fields and weights, non-finite values.

Every outcome of ``Teacher.load`` on a mutated file must be either a teacher whose ``log_prob``
is finite on sampled inputs, or a ``TeacherLoadError``/``ValueError`` with a message; never
another exception, never unbounded memory.
"""

from __future__ import annotations

import copy
import io
import json
import struct
import tracemalloc
import zipfile

import numpy as np
import pytest
import torch as th
from helpers import SMALL
from stable_baselines3 import PPO, SAC

from mompo_sb3 import MOMPO, Teacher, TeacherLoadError
from mompo_sb3.teachers import MAX_DATA_BYTES

N_MUTATIONS = 240  # per source file kind, data and weights together


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz")
    models = {
        "mompo": MOMPO(
            "MlpPolicy",
            "Pendulum-v1",
            seed=0,
            **{**SMALL, "policy_kwargs": dict(net_arch=dict(pi=[16, 16], qf=[16]), normalize_observations=True)},
        ),  # fmt: skip
        "sac": SAC("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[16, 16]), seed=0),
        "ppo": PPO("MlpPolicy", "Pendulum-v1", policy_kwargs=dict(net_arch=[16, 16]), n_steps=64, seed=0),
    }
    out = {}
    for name, model in models.items():
        model.save(folder / name)
        with zipfile.ZipFile(folder / f"{name}.zip") as archive:
            data = json.loads(archive.read("data"))
            state = th.load(io.BytesIO(archive.read("policy.pth")), weights_only=True)
        out[name] = (data, state)
    return out


def write_zip(path, data_bytes: bytes, state) -> None:
    buffer = io.BytesIO()
    th.save(state, buffer)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("data", data_bytes)
        archive.writestr("policy.pth", buffer.getvalue())


def random_value(rng):
    return [None, 7, -1, 3.5, "x", "[1, 2", [], [1, "a"], {}, {":type:": "<class 'gymnasium.spaces.box.Box'>"}, True][
        rng.integers(11)
    ]


def mutate_data(data: dict, rng) -> dict:
    data = copy.deepcopy(data)
    kind = rng.integers(5)
    keys = ["observation_space", "action_space", "policy_class", "policy_kwargs"]
    key = keys[rng.integers(len(keys))]
    if kind == 0:
        data.pop(key, None)
    elif kind == 1:
        data[key] = random_value(rng)
    elif kind == 2 and isinstance(data.get(key), dict) and data[key]:
        field = list(data[key])[rng.integers(len(data[key]))]
        data[key][field] = random_value(rng) if rng.random() < 0.5 else None
    elif kind == 3:  # reshape a space
        space = data["observation_space" if rng.random() < 0.5 else "action_space"]
        space["_shape"] = [int(rng.integers(0, 6))] * int(rng.integers(1, 3))
    else:  # a lying architecture
        data["policy_kwargs"] = {**(data.get("policy_kwargs") or {}), "net_arch": [int(rng.integers(1, 64))] * 2}
    return data


def mutate_state(state: dict, rng) -> dict:
    state = dict(state)
    name = list(state)[rng.integers(len(state))]
    kind = rng.integers(5)
    if kind == 0:
        del state[name]
    elif kind == 1:  # resized
        state[name] = th.randn(*[int(v) for v in rng.integers(1, 20, size=rng.integers(1, 3))])
    elif kind == 2:
        bad = state[name].clone().float()
        if bad.numel():
            bad.view(-1)[rng.integers(bad.numel())] = [float("nan"), float("inf"), -float("inf")][rng.integers(3)]
        state[name] = bad
    elif kind == 3:
        state[name] = state[name].long() if state[name].is_floating_point() else state[name].float()
    else:
        state[name] = state[name].flatten()
    return state


@pytest.mark.parametrize("kind", ["mompo", "sac", "ppo"])
def test_every_mutation_loads_a_working_teacher_or_is_refused_with_a_message(sources, kind, tmp_path):
    data, state = sources[kind]
    rng = np.random.default_rng({"mompo": 0, "sac": 1, "ppo": 2}[kind])
    outcomes = {"loaded": 0, "refused": 0}
    obs = th.as_tensor(rng.uniform(-2, 2, (16, 3)), dtype=th.float32)
    actions = th.as_tensor(rng.uniform(-1, 1, (5, 16, 1)), dtype=th.float32)
    for i in range(N_MUTATIONS):
        mutated_data, mutated_state = data, state
        if i % 2 == 0:
            mutated_data = mutate_data(data, rng)
        else:
            mutated_state = mutate_state(state, rng)
        path = tmp_path / f"m{i}.zip"
        write_zip(path, json.dumps(mutated_data).encode(), mutated_state)
        try:
            teacher = Teacher.load(path)
        except (TeacherLoadError, ValueError) as err:  # TeacherLoadError is a ValueError
            assert str(err), f"mutation {i}: an empty message"
            outcomes["refused"] += 1
            continue
        log_prob = teacher.log_prob(obs, actions)
        assert log_prob.shape == (5, 16) and bool(th.isfinite(log_prob).all()), f"mutation {i}: non-finite log_prob"
        outcomes["loaded"] += 1
    print(kind, outcomes)
    assert outcomes["refused"] > N_MUTATIONS // 10 and outcomes["loaded"] > 0, outcomes


def test_non_finite_weights_are_refused_naming_the_tensor(sources, tmp_path):
    data, state = sources["mompo"]
    bad = dict(state)
    bad["actor.mean_head.bias"] = th.tensor([float("nan")])
    write_zip(tmp_path / "nan.zip", json.dumps(data).encode(), bad)
    with pytest.raises(TeacherLoadError, match=r"'actor.mean_head.bias' holds non-finite"):
        Teacher.load(tmp_path / "nan.zip")


def test_a_layer_that_does_not_chain_is_named_with_both_shapes(sources, tmp_path):
    data, state = sources["sac"]
    bad = dict(state)
    bad["actor.latent_pi.2.weight"] = th.randn(16, 9)
    bad["actor.latent_pi.2.bias"] = th.randn(16)
    write_zip(tmp_path / "chain.zip", json.dumps(data).encode(), bad)
    with pytest.raises(TeacherLoadError, match=r"hidden layer 1 takes 9 inputs, but layer 0's outputs is 16"):
        Teacher.load(tmp_path / "chain.zip")


def test_zip_bomb_is_refused_within_bounded_memory(sources, tmp_path):
    data, state = sources["mompo"]
    text = json.dumps(data)
    padded = text[:-1] + " " * (4 * MAX_DATA_BYTES) + "}"  # valid JSON, 32 MiB of whitespace
    write_zip(tmp_path / "bomb.zip", padded.encode(), state)
    assert (tmp_path / "bomb.zip").stat().st_size < 1 << 20  # a small file
    tracemalloc.start()
    with pytest.raises(TeacherLoadError, match="limit"):
        Teacher.load(tmp_path / "bomb.zip")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 8 << 20, f"peak {peak / 2**20:.1f} MiB while refusing a bomb"
    # Weights above the cap are refused too; the keyword raises the cap.
    write_zip(tmp_path / "ok.zip", text.encode(), state)
    with pytest.raises(TeacherLoadError, match="policy.pth"):
        Teacher.load(tmp_path / "ok.zip", max_weights_bytes=1000)
    assert Teacher.load(tmp_path / "ok.zip").kind == "mompo"


def test_a_header_that_lies_about_the_size_is_refused(sources, tmp_path):
    data, state = sources["mompo"]
    padded = json.dumps(data)[:-1] + " " * (2 * MAX_DATA_BYTES) + "}"
    write_zip(tmp_path / "liar.zip", padded.encode(), state)
    raw = bytearray((tmp_path / "liar.zip").read_bytes())
    # Rewrite the uncompressed size of 'data' in its local header and in the central directory to 1 KiB.
    for signature, offset in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
        start = raw.find(signature)
        raw[start + offset : start + offset + 4] = struct.pack("<I", 1024)
    (tmp_path / "liar.zip").write_bytes(bytes(raw))
    tracemalloc.start()
    with pytest.raises(TeacherLoadError):
        Teacher.load(tmp_path / "liar.zip")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 8 << 20
