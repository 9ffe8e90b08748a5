"""Teachers: frozen Gaussian policies read from SB3 zips, and the objectives that use them.

A teacher enters MO-MPO as a value objective with ``Q_T(s, a) = log pi_T(a | s)`` on the
sampled actions, so its improved distribution is ``q_T ∝ pi_old · pi_T^(1/eta)`` and its
bound epsilon caps how far one step may move toward it (Mishra et al.). A negative epsilon
moves away from the teacher (``Q = -log pi_T``, bound ``|epsilon|``).

Loading never executes code from the file: SB3's ``load`` unpickles the zip's ``data``
(cloudpickle), so a downloaded zip could run anything. :meth:`Teacher.load` reads only the
JSON text of ``data`` (never its ``:serialized:`` pickles) and the weights with
``torch.load(weights_only=True)``, then rebuilds the network from plain numbers.
"""

from __future__ import annotations

import ast
import io
import json
import math
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from torch import nn
from torch.nn import functional as F

from mompo_sb3.losses import gaussian_log_prob
from mompo_sb3.objectives import ValueObjective
from mompo_sb3.policies import SAC_LOG_STD_MAX, SAC_LOG_STD_MIN

_ACTIVATIONS = {"ReLU": nn.ReLU, "Tanh": nn.Tanh, "ELU": nn.ELU, "LeakyReLU": nn.LeakyReLU, "GELU": nn.GELU,
                "SiLU": nn.SiLU}  # fmt: skip
# Which SB3 policy class (by the class that defines __init__) is which kind of teacher.
_POLICY_KINDS = {
    "SACPolicy": "sac",
    "MultiInputPolicy": "sac",  # sac's MultiInputPolicy subclasses SACPolicy; refused later for Dict spaces
    "TQCPolicy": "sac",  # sb3_contrib TQC: the same squashed-Gaussian actor
    "ActorCriticPolicy": "gaussian",  # PPO, A2C
    "MOMPOPolicy": "mompo",
    "MultiInputMOMPOPolicy": "mompo",
}
_DETERMINISTIC = {"TD3Policy": "TD3/DDPG", "DDPGPolicy": "DDPG"}
_TANH_EPS = 1e-6  # SB3's SquashedDiagGaussianDistribution epsilon


class TeacherLoadError(ValueError):
    """A teacher file is missing, corrupt, or holds a policy that cannot be a teacher."""


#: Largest inflated size of a teacher zip's ``data`` entry (JSON). A model's JSON is ~15 KB;
#: models that embed teachers carry them pickled in it (~1 MB per humanoid teacher).
MAX_DATA_BYTES = 8 << 20
#: Default largest inflated size of ``policy.pth``: the shipped teachers' weights are under
#: 1 MB, a whole paper-sized humanoid MOMPO model (critics and targets included) ~10 MB.
#: ``Teacher.load(..., max_weights_bytes=...)`` raises it.
MAX_WEIGHTS_BYTES = 64 << 20
_CHUNK = 1 << 20


def _read_capped(archive: zipfile.ZipFile, name: str, limit: int, source: Path) -> bytes:
    """An entry's bytes, refusing it as soon as inflating passes ``limit`` (the header's size can lie)."""
    declared = archive.getinfo(name).file_size
    if declared > limit:
        raise TeacherLoadError(f"{source}: entry {name!r} declares {declared} bytes inflated, above the limit of {limit}")
    chunks, total = [], 0
    with archive.open(name) as stream:
        while chunk := stream.read(_CHUNK):
            total += len(chunk)
            if total > limit:
                raise TeacherLoadError(f"{source}: entry {name!r} inflates past the limit of {limit} bytes (a zip bomb?)")
            chunks.append(chunk)
    return b"".join(chunks)


def _check_finite(state: dict[str, th.Tensor], source: str) -> None:
    for name, tensor in state.items():
        if not isinstance(tensor, th.Tensor):
            raise TeacherLoadError(f"{source}: weights entry {name!r} is a {type(tensor).__name__}, not a tensor")
        if tensor.is_floating_point() and not bool(th.isfinite(tensor).all()):
            raise TeacherLoadError(f"{source}: tensor {name!r} holds non-finite values (NaN or inf)")


def _check_chain(layers: list[nn.Linear], heads: dict[str, nn.Linear], obs_size: int, action_size: int, source: str) -> None:
    """Each layer's inputs = the previous layer's outputs, the first = the observation size, heads = the action size."""
    width = obs_size
    for index, layer in enumerate(layers):
        if layer.in_features != width:
            what = "the observation size" if index == 0 else f"layer {index - 1}'s outputs"
            raise TeacherLoadError(f"{source}: hidden layer {index} takes {layer.in_features} inputs, but {what} is {width} "
                                   f"(weight shape {tuple(layer.weight.shape)})")  # fmt: skip
        width = layer.out_features
    for name, head in heads.items():
        if head.in_features != width or head.out_features != action_size:
            raise TeacherLoadError(f"{source}: head {name!r} has weight shape {tuple(head.weight.shape)}, expected "
                                   f"{(action_size, width)} (action size {action_size}, last hidden width {width})")  # fmt: skip


def _parse_number_list(text: Any) -> np.ndarray:
    if isinstance(text, list):
        return np.asarray(text, dtype=np.float64)
    tokens = re.sub(r"[\[\],]", " ", str(text)).split()
    if "..." in tokens:
        raise TeacherLoadError("the saved space bounds are abbreviated ('...'); cannot rebuild the space")
    return np.asarray([float(t) for t in tokens], dtype=np.float64)


def _box_from_json(entry: Any, what: str) -> spaces.Box:
    if not isinstance(entry, dict) or "Box" not in str(entry.get(":type:", "")):
        kind = entry.get(":type:") if isinstance(entry, dict) else type(entry).__name__
        raise TeacherLoadError(f"teachers need Box {what} spaces; the file has {kind}")
    shape_field = entry.get("_shape", entry.get("shape"))
    shape = tuple(int(v) for v in (shape_field if isinstance(shape_field, list) else _parse_number_list(shape_field)))
    low = _parse_number_list(entry["low"]).reshape(shape)
    high = _parse_number_list(entry["high"]).reshape(shape)
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), shape=shape, dtype=np.float32)


def _literal(value: Any) -> Any:
    """policy_kwargs entries are JSON or, when SB3 could not encode them, text: read text as a literal."""
    if isinstance(value, str):
        try:
            return ast.literal_eval(value)
        except (ValueError, SyntaxError):
            return value
    return value


def _activation_from(policy_kwargs: dict, default: str) -> type[nn.Module]:
    entry = policy_kwargs.get("activation_fn")
    if entry is None:
        return _ACTIVATIONS[default]
    text = json.dumps(entry) if not isinstance(entry, str) else entry
    for name, cls in _ACTIVATIONS.items():
        if re.search(rf"\b{name}\b", text):
            return cls
    raise TeacherLoadError(
        f"unsupported activation_fn in the teacher's policy_kwargs: {text[:120]}; allowed: {sorted(_ACTIVATIONS)}"
    )


def _linear_stack(state: dict[str, th.Tensor], prefix: str) -> list[nn.Linear]:
    """Linear layers ``prefix.{i}.weight`` in index order, rebuilt from their weights."""
    pattern = re.escape(prefix) + r"\.(\d+)\.weight"
    indices = sorted({int(m.group(1)) for k, v in state.items() if (m := re.fullmatch(pattern, k)) and v.dim() == 2})
    return [_linear_from(state, f"{prefix}.{i}") for i in indices]


def _linear_from(state: dict[str, th.Tensor], name: str) -> nn.Linear:
    weight, bias = state[f"{name}.weight"], state[f"{name}.bias"]
    if weight.dim() != 2 or tuple(bias.shape) != (weight.shape[0],) or 0 in weight.shape:
        raise TeacherLoadError(f"layer {name!r}: weight shape {tuple(weight.shape)} and bias shape {tuple(bias.shape)} "
                               "do not make a linear layer")  # fmt: skip
    layer = nn.Linear(weight.shape[1], weight.shape[0])
    layer.weight.data.copy_(weight)
    layer.bias.data.copy_(bias)
    return layer


class Teacher(nn.Module):
    """A frozen stochastic Gaussian policy: ``log_prob(obs, actions)`` with no gradient to it.

    ``kind`` is ``"sac"`` (squashed Gaussian of SAC/TQC, with the exact tanh correction),
    ``"gaussian"`` (PPO/A2C diagonal Gaussian, state-independent stddev) or ``"mompo"``.
    Actions are in the teacher's *policy units*: [-1, 1]-normalised for SAC, TQC and MOMPO,
    env units for PPO/A2C. :meth:`log_prob_env` takes env-unit actions.

    Build one with :meth:`load`. Optional observation normalisation (a teacher trained under
    ``VecNormalize``): pass ``obs_mean``/``obs_var`` (or :meth:`with_vecnormalize`).
    """

    obs_mean: th.Tensor
    obs_std: th.Tensor
    action_low: th.Tensor
    action_high: th.Tensor
    stddev_head: nn.Module | None
    log_std: nn.Parameter
    stddev_scale: th.Tensor

    def __init__(self, kind: str, encoder: nn.Module, mean_head: nn.Module, stddev: nn.Module | nn.Parameter,
                 observation_space: spaces.Box, action_space: spaces.Box, std_scale: float = 1.0,
                 min_std: float = 0.0, source: str = "", squashed: bool | None = None,
                 log_std_head: bool | None = None) -> None:  # fmt: skip
        super().__init__()
        self.kind, self.encoder, self.mean_head = kind, encoder, mean_head
        #: actions are tanh of the Gaussian's samples (SAC, TQC, MOMPO with ``squash_actions``)
        self.squashed = kind == "sac" if squashed is None else bool(squashed)
        #: the stddev head gives a log-stddev clipped to [-20, 2] (SAC, TQC, MOMPO with ``actor_heads="sac"``)
        self.log_std_head = kind == "sac" if log_std_head is None else bool(log_std_head)
        if isinstance(stddev, nn.Parameter):
            self.log_std = stddev  # PPO: a parameter vector
            self.stddev_head = None
        else:
            self.stddev_head = stddev
        self.observation_space, self.action_space = observation_space, action_space
        self.std_scale, self.min_std, self.source = float(std_scale), float(min_std), source
        self.register_buffer("obs_mean", th.zeros(observation_space.shape))
        self.register_buffer("obs_std", th.ones(observation_space.shape))
        self.register_buffer("action_low", th.as_tensor(action_space.low, dtype=th.float32))
        self.register_buffer("action_high", th.as_tensor(action_space.high, dtype=th.float32))
        self.register_buffer("stddev_scale", th.ones(int(np.prod(action_space.shape))), persistent=False)
        self.clip_obs = math.inf
        self.requires_grad_(False)
        self.eval()

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, path: str | Path, device: str | th.device = "cpu", max_weights_bytes: int = MAX_WEIGHTS_BYTES) -> Teacher:
        """Read a saved SB3 model zip (MOMPO, SAC, TQC, PPO, A2C) without unpickling anything.

        Made for files you did not make: nothing in the file is executed, entries inflating past
        :data:`MAX_DATA_BYTES` (JSON) or ``max_weights_bytes`` are refused while inflating, and the
        rebuilt network is checked against the declared spaces (each layer's shape) and for
        non-finite weights. Every refusal is a :class:`TeacherLoadError` naming what is wrong.
        """
        path = Path(path)
        if path.suffix != ".zip" and not path.exists():
            path = path.with_suffix(".zip")
        if not path.exists():
            raise FileNotFoundError(f"teacher file {str(path)!r} does not exist")
        try:
            with zipfile.ZipFile(path) as archive:
                names = set(archive.namelist())
                if "data" not in names or "policy.pth" not in names:
                    raise TeacherLoadError(
                        f"{path} is not an SB3 model zip (needs 'data' and 'policy.pth'; has {sorted(names)})"
                    )
                data = json.loads(_read_capped(archive, "data", MAX_DATA_BYTES, path).decode("utf-8"))
                weights = _read_capped(archive, "policy.pth", int(max_weights_bytes), path)
                state = th.load(io.BytesIO(weights), map_location="cpu", weights_only=True)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError) as err:
            raise TeacherLoadError(f"{path} is not a valid zip file: {err}") from err
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise TeacherLoadError(f"{path}: its 'data' entry is not valid JSON ({err})") from err
        except Exception as err:  # torch's weights_only unpickler refuses anything but tensors
            if isinstance(err, TeacherLoadError):
                raise
            raise TeacherLoadError(f"{path}: cannot read its weights safely ({type(err).__name__}: {err})") from err
        if not isinstance(data, dict) or not isinstance(state, dict):
            raise TeacherLoadError(f"{path}: 'data' must be a JSON object and 'policy.pth' a dict of tensors")
        teacher = cls.from_parts(data, state, source=str(path))
        return teacher.to(device)

    @classmethod
    def from_parts(cls, data: dict[str, Any], state: dict[str, th.Tensor], source: str = "") -> Teacher:
        policy_entry = data.get("policy_class", {})
        init_repr = str(policy_entry.get("__init__", "")) if isinstance(policy_entry, dict) else ""
        match = re.search(r"<function (\w+)\.__init__", init_repr)
        policy_name = match.group(1) if match else "unknown"
        if policy_name in _DETERMINISTIC:
            raise TeacherLoadError(
                f"{source}: a {_DETERMINISTIC[policy_name]} policy is deterministic; KL(pi || pi_teacher) is undefined "
                "for a policy with no density. Use a stochastic Gaussian teacher (MOMPO, SAC, TQC, PPO, A2C)."
            )
        kind = _POLICY_KINDS.get(policy_name)
        if kind is None:
            raise TeacherLoadError(f"{source}: unsupported policy class {policy_name!r}; supported: {sorted(_POLICY_KINDS)}")
        _check_finite(state, source)
        try:
            observation_space = _box_from_json(data.get("observation_space"), "observation")
            action_space = _box_from_json(data.get("action_space"), "action")
        except TeacherLoadError as err:
            raise TeacherLoadError(f"{source}: {err}") from None
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise TeacherLoadError(f"{source}: the saved spaces cannot be read ({type(err).__name__}: {err})") from None
        if len(observation_space.shape) != 1 or len(action_space.shape) != 1 or 0 in (*observation_space.shape,
                                                                                     *action_space.shape):  # fmt: skip
            raise TeacherLoadError(f"{source}: teachers need flat Box spaces, got observation {observation_space.shape} "
                                   f"and action {action_space.shape}")  # fmt: skip
        if not (np.all(np.isfinite(action_space.low)) and np.all(np.isfinite(action_space.high))
                and np.all(action_space.low < action_space.high)):  # fmt: skip
            raise TeacherLoadError(f"{source}: the action space bounds must be finite with low < high")
        obs_size, action_size = int(observation_space.shape[0]), int(action_space.shape[0])
        policy_kwargs = {k: _literal(v) for k, v in (data.get("policy_kwargs") or {}).items()} if isinstance(
            data.get("policy_kwargs"), dict) else {}  # fmt: skip
        if policy_kwargs.get("use_sde") is True or data.get("use_sde") is True:
            raise TeacherLoadError(f"{source}: gSDE policies (use_sde=True) are not supported as teachers")
        try:
            if kind == "sac":
                activation = _activation_from(policy_kwargs, "ReLU")
                layers = _linear_stack(state, "actor.latent_pi")
                mu, log_std_head = _linear_from(state, "actor.mu"), _linear_from(state, "actor.log_std")
                _check_chain(layers, {"actor.mu": mu, "actor.log_std": log_std_head}, obs_size, action_size, source)
                encoder = nn.Sequential(*[m for layer in layers for m in (layer, activation())])
                return cls("sac", encoder, mu, log_std_head, observation_space, action_space, source=source)
            if kind == "gaussian":
                activation = _activation_from(policy_kwargs, "Tanh")
                layers = _linear_stack(state, "mlp_extractor.policy_net")
                action_net = _linear_from(state, "action_net")
                _check_chain(layers, {"action_net": action_net}, obs_size, action_size, source)
                if tuple(state["log_std"].shape) != (action_size,):
                    raise TeacherLoadError(f"{source}: log_std has shape {tuple(state['log_std'].shape)}, expected "
                                           f"({action_size},) (the action size)")  # fmt: skip
                encoder = nn.Sequential(*[m for layer in layers for m in (layer, activation())])
                log_std = nn.Parameter(state["log_std"].clone(), requires_grad=False)
                return cls("gaussian", encoder, action_net, log_std, observation_space, action_space, source=source)
            return cls._mompo_from_parts(state, policy_kwargs, observation_space, action_space, source)
        except KeyError as err:
            raise TeacherLoadError(f"{source}: the weights lack {err} expected for a {policy_name} teacher") from err

    @classmethod
    def _mompo_from_parts(cls, state: dict[str, th.Tensor], policy_kwargs: dict[str, Any], observation_space: spaces.Box,
                          action_space: spaces.Box, source: str) -> Teacher:  # fmt: skip
        """A MOMPO teacher: the model's own :class:`~mompo_sb3.policies.GaussianActor`, rebuilt from the
        saved policy kwargs (plain numbers only), with its saved weights loaded into it."""
        from mompo_sb3.policies import ACTOR_HEADS, DEFAULT_POLICY_ARCH, TORSOS, GaussianActor

        net_arch = policy_kwargs.get("net_arch")
        arch = net_arch.get("pi") if isinstance(net_arch, dict) else net_arch
        arch = list(DEFAULT_POLICY_ARCH) if arch is None else arch
        if not isinstance(arch, (list, tuple)) or not arch or not all(isinstance(v, int) and 0 < v <= 1 << 16 for v in arch):
            raise TeacherLoadError(f"{source}: the policy's net_arch {net_arch!r} is not a list of layer sizes")
        init_std = float(policy_kwargs.get("init_std", 0.5))
        min_std = float(policy_kwargs.get("min_std", 1e-6))
        if not (init_std > 0 and math.isfinite(init_std) and min_std >= 0 and math.isfinite(min_std)):
            raise TeacherLoadError(f"{source}: init_std/min_std must be finite, > 0 and >= 0; got {init_std!r}, {min_std!r}")
        torso, heads = policy_kwargs.get("torso", "layernorm"), policy_kwargs.get("actor_heads", "mpo")
        if torso not in TORSOS:
            raise TeacherLoadError(f"{source}: the policy's torso {torso!r} is not one of {TORSOS}")
        if heads not in ACTOR_HEADS:
            raise TeacherLoadError(f"{source}: the policy's actor_heads {heads!r} is not one of {ACTOR_HEADS}")
        actor_state = {k[len("actor.") :]: v for k, v in state.items() if k.startswith("actor.")}
        if not actor_state:
            raise TeacherLoadError(f"{source}: the weights hold no 'actor.' tensors")
        # Shapes first, from the declared sizes alone, so that a lying net_arch allocates nothing.
        obs_size, action_size = int(np.prod(observation_space.shape)), int(np.prod(action_space.shape))
        if torso == "layernorm":
            linear_indices = [0] + [3 + 2 * k for k in range(len(arch) - 1)]  # Linear, LN, Tanh, (Linear, ELU)*
        else:
            linear_indices = [2 * k for k in range(len(arch))]  # (Linear, ReLU)*
        inputs = [obs_size, *arch[:-1]]
        expected_shapes: dict[str, tuple[int, ...]] = {
            f"encoder.{i}.weight": (size, width) for i, size, width in zip(linear_indices, arch, inputs, strict=True)
        }
        expected_shapes.update({"mean_head.weight": (action_size, arch[-1]), "stddev_head.weight": (action_size, arch[-1])})
        if torso == "layernorm":
            expected_shapes["encoder.1.weight"] = (arch[0],)
        for name, shape in expected_shapes.items():
            found = actor_state.get(name)
            if found is None:
                raise TeacherLoadError(
                    f"{source}: the weights lack actor.{name} of a MOMPO teacher with net_arch {list(arch)}"
                )
            if tuple(found.shape) != shape:
                raise TeacherLoadError(f"{source}: layer actor.{name} has shape {tuple(found.shape)}, but the declared spaces "
                                       f"(observation {obs_size}, action {action_size}) and net_arch {list(arch)} need {shape}")  # fmt: skip
        n_epsilons = 0
        if "epsilon_head.net.4.bias" in actor_state:
            n_epsilons = int(actor_state["epsilon_head.net.4.bias"].reshape(-1).shape[0])
            if not 0 < n_epsilons <= 64:
                raise TeacherLoadError(f"{source}: actor.epsilon_head has {n_epsilons} outputs (allowed: 1 to 64)")
        actor = GaussianActor(obs_size, action_size, arch, init_std, min_std, n_epsilons, torso=torso, heads=heads)
        expected = actor.state_dict()
        missing = sorted(set(expected) - set(actor_state))
        if missing:
            raise TeacherLoadError(f"{source}: the weights lack {', '.join('actor.' + k for k in missing)} of a MOMPO teacher "
                                   f"with net_arch {list(arch)}")  # fmt: skip
        for name, tensor in expected.items():
            if tuple(actor_state[name].shape) != tuple(tensor.shape):
                raise TeacherLoadError(f"{source}: layer actor.{name} has shape {tuple(actor_state[name].shape)}, but the "
                                       f"declared spaces (observation {obs_size}, action {action_space.shape[0]}) and "
                                       f"net_arch {list(arch)} need {tuple(tensor.shape)}")  # fmt: skip
        actor.load_state_dict({k: actor_state[k] for k in expected})
        squashed = policy_kwargs.get("squash_actions", False)
        if not isinstance(squashed, bool):
            raise TeacherLoadError(f"{source}: squash_actions must be true or false, got {squashed!r}")
        teacher = cls("mompo", actor.encoder, actor.mean_head, actor.stddev_head, observation_space, action_space,
                      std_scale=actor._std_scale, min_std=min_std, source=source, squashed=squashed,
                      log_std_head=heads == "sac")  # fmt: skip
        if "obs_normalizer.mean" in state or "obs_normalizer.var" in state:
            clip = policy_kwargs.get("obs_clip", 10.0)
            if not isinstance(clip, (int, float)) or isinstance(clip, bool):
                raise TeacherLoadError(f"{source}: obs_clip must be a number, got {clip!r}")
            teacher._apply_normalizer(state, float(clip), source)
        return teacher

    def _apply_normalizer(self, state: dict[str, th.Tensor], clip: float, source: str) -> None:
        """The running observation statistics a MOMPO model saved (``normalize_observations=True``)."""
        mean, var = state.get("obs_normalizer.mean"), state.get("obs_normalizer.var")
        if mean is None or var is None:
            raise TeacherLoadError(f"{source}: the observation statistics are incomplete (needs obs_normalizer.mean and .var)")
        for name, value in (("obs_normalizer.mean", mean), ("obs_normalizer.var", var)):
            if tuple(value.shape) != tuple(self.obs_mean.shape):
                raise TeacherLoadError(f"{source}: {name} has shape {tuple(value.shape)}, the observation space "
                                       f"{tuple(self.obs_mean.shape)}")  # fmt: skip
            if not bool(th.isfinite(value).all()) or (name.endswith("var") and bool((value < 0).any())):
                raise TeacherLoadError(f"{source}: {name} holds non-finite or negative values")
        if not (clip > 0 and math.isfinite(clip)):
            raise TeacherLoadError(f"{source}: obs_clip must be a finite number > 0, got {clip!r}")
        self.with_vecnormalize(mean, var, clip_obs=clip)  # the same formula as ObservationNormalizer (eps 1e-8)

    def with_vecnormalize(self, obs_mean, obs_var, clip_obs: float = 10.0, epsilon: float = 1e-8) -> Teacher:
        """Normalise observations as the teacher's VecNormalize did: clip((o - mean) / sqrt(var + eps))."""
        mean = th.as_tensor(np.asarray(obs_mean), dtype=th.float32)
        var = th.as_tensor(np.asarray(obs_var), dtype=th.float32)
        if mean.shape != self.obs_mean.shape or var.shape != self.obs_mean.shape:
            raise ValueError(f"VecNormalize statistics have shapes {tuple(mean.shape)}/{tuple(var.shape)}, "
                             f"the teacher's observations {tuple(self.obs_mean.shape)}")  # fmt: skip
        self.obs_mean.copy_(mean)
        self.obs_std.copy_(th.sqrt(var + epsilon))
        self.clip_obs = float(clip_obs)
        return self

    def with_stddev_scale(self, scale) -> Teacher:
        """Multiply the teacher's stddev per action dimension (in place; returns the teacher).

        A scale > 1 on a dimension makes the teacher indifferent there: its KL objective then barely
        constrains that part of the action (docs/teachers.md: composing teachers that each know one axis).
        """
        values = th.as_tensor(np.asarray(scale, dtype=np.float32).reshape(-1))
        if values.numel() == 1:
            values = values.expand_as(self.stddev_scale)
        if values.shape != self.stddev_scale.shape or not bool(th.isfinite(values).all()) or bool((values <= 0).any()):
            raise ValueError(f"stddev scale {np.asarray(scale).tolist()!r}: needs {self.stddev_scale.numel()} finite "
                             "values > 0 (one per action dimension) or one")  # fmt: skip
        self.stddev_scale.copy_(values.to(self.stddev_scale))
        return self

    # ------------------------------------------------------------------ densities
    def check_spaces(self, observation_space: spaces.Space, action_space: spaces.Space, name: str = "teacher") -> None:
        """Refuse a learner whose spaces do not match the teacher's, naming both shapes."""
        if not isinstance(observation_space, spaces.Box) or observation_space.shape != self.observation_space.shape:
            raise ValueError(f"{name}: the teacher's observation space has shape {self.observation_space.shape}, "
                             f"the learner's env {getattr(observation_space, 'shape', observation_space)}")  # fmt: skip
        if not isinstance(action_space, spaces.Box) or action_space.shape != self.action_space.shape:
            raise ValueError(f"{name}: the teacher's action space has shape {self.action_space.shape}, "
                             f"the learner's env {getattr(action_space, 'shape', action_space)}")  # fmt: skip

    def distribution(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """Mean and stddev [B, D] of the teacher's Gaussian (pre-tanh for SAC) in policy units."""
        obs = obs.float()
        if math.isfinite(self.clip_obs) or bool(th.any(self.obs_std != 1)):
            obs = ((obs - self.obs_mean) / self.obs_std).clamp(-self.clip_obs, self.clip_obs)
        hidden = self.encoder(obs.flatten(1))
        mean = self.mean_head(hidden)
        if self.kind == "gaussian":
            stddev = self.log_std.exp().expand_as(mean)
        else:
            assert self.stddev_head is not None
            if getattr(self, "log_std_head", self.kind == "sac"):  # teachers pickled before the option lack it
                stddev = self.stddev_head(hidden).clamp(SAC_LOG_STD_MIN, SAC_LOG_STD_MAX).exp()
            else:
                stddev = F.softplus(self.stddev_head(hidden)) * self.std_scale + self.min_std
        return mean, stddev * self.stddev_scale

    @th.no_grad()
    def log_prob(self, obs: th.Tensor, actions: th.Tensor, pre_tanh: bool = False) -> th.Tensor:
        """log pi_T(a | s): obs [B, ...], actions [B, D] or [N, B, D] in policy units -> [B] or [N, B].

        ``pre_tanh=True`` (a squashed teacher only; ignored otherwise): the density of ``atanh(a)``
        under the teacher's Gaussian, without the tanh's log-Jacobian. For a learner that squashes
        too, that is the density in the space where both Gaussians live: its KL to the learner is the
        same, and it does not reward actions near the bounds (the Jacobian term grows without bound there).
        """
        mean, stddev = self.distribution(obs)
        squeeze = actions.dim() == 2
        acts = actions.unsqueeze(0) if squeeze else actions
        if self.squashed:
            eps = th.finfo(acts.dtype).eps
            clipped = acts.clamp(-1.0 + eps, 1.0 - eps)
            gaussian_actions = 0.5 * (clipped.log1p() - (-clipped).log1p())  # atanh, as SB3's TanhBijector.inverse
            out = gaussian_log_prob(gaussian_actions, mean, stddev)
            if not pre_tanh:
                out = out - th.log(1 - clipped.pow(2) + _TANH_EPS).sum(-1)
        else:
            out = gaussian_log_prob(acts, mean, stddev)
        return out.squeeze(0) if squeeze else out

    @th.no_grad()
    def deterministic_action(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action for one observation, in env units: the Gaussian's mean (tanh'd
        for a squashed teacher), mapped from policy units [-1, 1] for SAC/TQC/MOMPO teachers."""
        mean, _ = self.distribution(th.as_tensor(np.asarray(obs)[None], dtype=th.float32))
        action = (th.tanh(mean) if self.squashed else mean)[0].cpu().numpy()
        if self.kind != "gaussian":
            low, high = self.action_space.low, self.action_space.high
            action = low + 0.5 * (np.clip(action, -1.0, 1.0) + 1.0) * (high - low)
        return action.astype(np.float32)

    def env_to_policy_units(self, actions: th.Tensor) -> th.Tensor:
        if self.kind == "gaussian":
            return actions
        return 2.0 * (actions - self.action_low) / (self.action_high - self.action_low) - 1.0

    def log_prob_env(self, obs: th.Tensor, env_actions: th.Tensor, pre_tanh: bool = False) -> th.Tensor:
        """log-density of env-unit actions (up to the constant Jacobian of the [-1, 1] scaling)."""
        return self.log_prob(obs, self.env_to_policy_units(env_actions), pre_tanh=pre_tanh)

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "source": self.source, "obs_shape": list(self.observation_space.shape),
                "action_shape": list(self.action_space.shape)}  # fmt: skip


class SwitchingTeacher(nn.Module):
    """Sequential composition: one teacher per state, chosen from one observation feature.

    ``below`` acts where ``obs[..., feature_index] < threshold``, ``above`` elsewhere (the
    paper: the stand teacher below a head height, the walk teacher above). Declared as data
    (index, threshold, two teachers), so it saves with the model.
    """

    def __init__(self, feature_index: int, threshold: float, below: Teacher, above: Teacher) -> None:
        super().__init__()
        if (
            below.observation_space.shape != above.observation_space.shape
            or below.action_space.shape != above.action_space.shape
        ):
            raise ValueError(
                f"switching teachers must share spaces: below {below.observation_space.shape}/{below.action_space.shape}, "
                f"above {above.observation_space.shape}/{above.action_space.shape}"
            )
        size = int(np.prod(below.observation_space.shape))
        if not -size <= int(feature_index) < size:
            raise ValueError(f"feature_index {feature_index} is outside the observation (size {size})")
        self.feature_index, self.threshold = int(feature_index), float(threshold)
        self.below, self.above = below, above
        self.observation_space, self.action_space = below.observation_space, below.action_space
        self.kind = "switching"

    def check_spaces(self, observation_space, action_space, name: str = "teacher") -> None:
        self.below.check_spaces(observation_space, action_space, name + " (below)")
        self.above.check_spaces(observation_space, action_space, name + " (above)")

    def selects_below(self, obs: th.Tensor) -> th.Tensor:  # [B] bool
        return obs.flatten(1)[:, self.feature_index] < self.threshold

    @th.no_grad()
    def log_prob(self, obs: th.Tensor, actions: th.Tensor, pre_tanh: bool = False) -> th.Tensor:
        below, above = self.below.log_prob(obs, actions, pre_tanh), self.above.log_prob(obs, actions, pre_tanh)
        return th.where(self.selects_below(obs), below, above)

    def log_prob_env(self, obs: th.Tensor, env_actions: th.Tensor, pre_tanh: bool = False) -> th.Tensor:
        low = self.below.log_prob_env(obs, env_actions, pre_tanh)
        high = self.above.log_prob_env(obs, env_actions, pre_tanh)
        return th.where(self.selects_below(obs), low, high)

    def describe(self) -> dict[str, Any]:
        return {"kind": "switching", "feature_index": self.feature_index, "threshold": self.threshold,
                "below": self.below.describe(), "above": self.above.describe()}  # fmt: skip


#: The per-action forms of a teacher objective (``MOMPO(teacher_objective=...)``).
TEACHER_OBJECTIVES = ("log_prob", "log_ratio")


def check_teacher_objective(form: Any) -> str:
    if not isinstance(form, str) or form not in TEACHER_OBJECTIVES:
        raise ValueError(f"teacher_objective must be one of {TEACHER_OBJECTIVES}, got {form!r}")
    return form


class TeacherObjective(ValueObjective):
    """A teacher's value objective, per sampled action (``-`` it when epsilon < 0: move away):

    - ``form="log_prob"``: ``Q_T(s, a) = log pi_T(a | s)``. The E-step's target
      ``q ∝ pi_old · pi_T^(1/eta)`` is always narrower than ``pi_old``; its fixed point is the
      teacher's mode (the student's stddev keeps shrinking).
    - ``form="log_ratio"``: ``Q_T(s, a) = log pi_T(a | s) - log pi_old(a | s)``, the per-action form
      of ``-KL(pi || pi_T)``, the paper's objective: ``q ∝ pi_old^(1 - 1/eta) · pi_T^(1/eta)``, whose
      fixed point is ``pi_T`` itself (a student equal to its teacher gets no push from it).
      ``pi_old`` is the policy the samples are drawn from (:func:`mompo_sb3.update.target_pass`),
      its density taken where the teacher's is: exact when the learner and the teacher are both
      squashed (both before the tanh) or both unsquashed.

    The learner's sampled actions (normalised units of the learner's action space) are mapped
    to env units, then to the teacher's policy units. ``epsilon="learned"`` makes the bound a
    per-state output of the policy (see ``MOMPO(teacher_epsilon="learned")``). A squashed
    teacher's density is taken before its tanh, for every learner (:meth:`Teacher.log_prob`
    with ``pre_tanh``; an unsquashed learner's actions are clipped to the bounds first): the
    tanh's log-Jacobian (up to ~+13.6 nats per dimension near the bounds) would otherwise reward
    saturated actions wherever the teacher is wide.
    """

    allows_negative_epsilon = True  # a negative bound: "move away from this teacher"

    def __init__(self, name: str, teacher: Teacher | SwitchingTeacher, epsilon: float | str = 0.1,
                 form: str = "log_prob") -> None:  # fmt: skip
        learned = isinstance(epsilon, str) and epsilon == "learned"
        if isinstance(epsilon, str) and not learned:
            raise ValueError(f"teacher epsilon must be a number or 'learned', got {epsilon!r}")
        super().__init__(name, 0.1 if learned else float(epsilon))
        self.learned = learned
        self.teacher = teacher
        self.form = check_teacher_objective(form)
        self.action_low: th.Tensor | None = None
        self.action_high: th.Tensor | None = None
        self.pre_tanh = True

    @property
    def subtracts_old_log_prob(self) -> bool:
        return getattr(self, "form", "log_prob") == "log_ratio"  # objectives pickled before the option lack it

    @property
    def sign(self) -> float:
        return -1.0 if self.epsilon < 0 else 1.0

    @property
    def kl_bound(self) -> float:
        return abs(self.epsilon)

    def bind(self, observation_space: spaces.Space, action_space: spaces.Box) -> None:
        self.teacher.check_spaces(observation_space, action_space, self.name)
        self.action_low = th.as_tensor(action_space.low, dtype=th.float32).reshape(-1)
        self.action_high = th.as_tensor(action_space.high, dtype=th.float32).reshape(-1)

    def to(self, device) -> TeacherObjective:
        self.teacher.to(device)
        if self.action_low is not None and self.action_high is not None:
            self.action_low, self.action_high = self.action_low.to(device), self.action_high.to(device)
        return self

    def q_values(self, observations, actions: th.Tensor) -> th.Tensor:
        if self.action_low is None or self.action_high is None:
            raise RuntimeError(f"teacher objective {self.name!r} is not bound to an action space (MOMPO binds it)")
        env_actions = self.action_low + 0.5 * (actions + 1.0) * (self.action_high - self.action_low)
        return self.sign * self.teacher.log_prob_env(observations, env_actions, pre_tanh=self.pre_tanh)

    def describe(self) -> dict[str, Any]:
        return {"class": "TeacherObjective", "name": self.name, "epsilon": "learned" if self.learned else self.epsilon,
                "form": getattr(self, "form", "log_prob"), "teacher": self.teacher.describe()}  # fmt: skip


class TeacherNotFoundError(FileNotFoundError):
    """A teacher source that is neither a file nor the name of a shipped teacher."""


def resolve_teacher(source: str | Path) -> Path:
    """The zip of a teacher source: a file path (with or without ``.zip``), else the name of a shipped
    teacher (``mompo_teachers.available()``). A file that exists wins over a shipped name; neither is a
    :class:`TeacherNotFoundError` listing the shipped names. The one resolver of MOMPO's ``teachers=``,
    the experiments' ``TeacherSpec.source`` and the examples."""
    path = Path(source)
    for candidate in (path, path.with_suffix(".zip")):
        if candidate.is_file():
            return candidate
    import mompo_teachers

    if isinstance(source, str) and source in mompo_teachers.available():
        return mompo_teachers.path(source)
    raise TeacherNotFoundError(
        f"teacher {str(source)!r} is neither a file nor a shipped teacher; shipped: {mompo_teachers.available()}"
    )


def build_teacher_objectives(teachers, teacher_epsilon, form: str = "log_prob") -> list[TeacherObjective]:
    """Teacher objectives from MOMPO's ``teachers`` / ``teacher_epsilon`` / ``teacher_objective`` arguments."""
    check_teacher_objective(form)
    if isinstance(teachers, dict):
        named = list(teachers.items())
    else:
        named = [(f"teacher_{i}", t) for i, t in enumerate(teachers)]
    if not named:
        return []
    if isinstance(teacher_epsilon, str) or np.isscalar(teacher_epsilon):
        bounds: list[Any] = [teacher_epsilon] * len(named)
    else:
        bounds = list(teacher_epsilon)
        if len(bounds) != len(named):
            raise ValueError(f"teacher_epsilon has {len(bounds)} bounds for {len(named)} teachers")
        if any(isinstance(b, str) for b in bounds) and not all(b == "learned" for b in bounds):
            raise ValueError("teacher_epsilon='learned' applies to all teachers at once; got a mix")
    objectives = []
    for (name, teacher), bound in zip(named, bounds, strict=True):
        if isinstance(teacher, (str, Path)):
            teacher = Teacher.load(resolve_teacher(teacher))
        if not isinstance(teacher, (Teacher, SwitchingTeacher)):
            raise TypeError(f"teacher {name!r} must be a Teacher, a SwitchingTeacher or a path, got {type(teacher).__name__}")
        objectives.append(TeacherObjective(name, teacher, bound, form))
    return objectives


__all__ = [
    "TEACHER_OBJECTIVES",
    "SwitchingTeacher",
    "Teacher",
    "TeacherLoadError",
    "TeacherNotFoundError",
    "TeacherObjective",
    "build_teacher_objectives",
    "resolve_teacher",
]
