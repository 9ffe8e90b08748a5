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
_SAC_LOG_STD_MIN, _SAC_LOG_STD_MAX = -20.0, 2.0
_TANH_EPS = 1e-6  # SB3's SquashedDiagGaussianDistribution epsilon


class TeacherLoadError(ValueError):
    """A teacher file is missing, corrupt, or holds a policy that cannot be a teacher."""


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

    def __init__(self, kind: str, encoder: nn.Module, mean_head: nn.Module, stddev: nn.Module | nn.Parameter,
                 observation_space: spaces.Box, action_space: spaces.Box, std_scale: float = 1.0,
                 min_std: float = 0.0, source: str = "") -> None:  # fmt: skip
        super().__init__()
        self.kind, self.encoder, self.mean_head = kind, encoder, mean_head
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
        self.clip_obs = math.inf
        self.requires_grad_(False)
        self.eval()

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, path: str | Path, device: str | th.device = "cpu") -> Teacher:
        """Read a saved SB3 model zip (MOMPO, SAC, TQC, PPO, A2C) without unpickling anything."""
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
                data = json.loads(archive.read("data").decode("utf-8"))
                state = th.load(io.BytesIO(archive.read("policy.pth")), map_location="cpu", weights_only=True)
        except zipfile.BadZipFile as err:
            raise TeacherLoadError(f"{path} is not a valid zip file: {err}") from err
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise TeacherLoadError(f"{path}: its 'data' entry is not valid JSON ({err})") from err
        except Exception as err:  # torch's weights_only unpickler refuses anything but tensors
            if isinstance(err, TeacherLoadError):
                raise
            raise TeacherLoadError(f"{path}: cannot read its weights safely ({type(err).__name__}: {err})") from err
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
        observation_space = _box_from_json(data.get("observation_space"), "observation")
        action_space = _box_from_json(data.get("action_space"), "action")
        policy_kwargs = {k: _literal(v) for k, v in (data.get("policy_kwargs") or {}).items()} if isinstance(
            data.get("policy_kwargs"), dict) else {}  # fmt: skip
        if policy_kwargs.get("use_sde") is True or data.get("use_sde") is True:
            raise TeacherLoadError(f"{source}: gSDE policies (use_sde=True) are not supported as teachers")
        try:
            if kind == "sac":
                activation = _activation_from(policy_kwargs, "ReLU")
                layers = _linear_stack(state, "actor.latent_pi")
                encoder = nn.Sequential(*[m for layer in layers for m in (layer, activation())])
                return cls("sac", encoder, _linear_from(state, "actor.mu"), _linear_from(state, "actor.log_std"),
                           observation_space, action_space, source=source)  # fmt: skip
            if kind == "gaussian":
                activation = _activation_from(policy_kwargs, "Tanh")
                layers = _linear_stack(state, "mlp_extractor.policy_net")
                encoder = nn.Sequential(*[m for layer in layers for m in (layer, activation())])
                log_std = nn.Parameter(state["log_std"].clone(), requires_grad=False)
                return cls("gaussian", encoder, _linear_from(state, "action_net"), log_std, observation_space,
                           action_space, source=source)  # fmt: skip
            # MOMPO: Linear -> LayerNorm -> tanh, then Linear -> ELU.
            layers = _linear_stack(state, "actor.encoder")
            norm = nn.LayerNorm(state["actor.encoder.1.weight"].shape[0])
            norm.weight.data.copy_(state["actor.encoder.1.weight"])
            norm.bias.data.copy_(state["actor.encoder.1.bias"])
            modules: list[nn.Module] = [layers[0], norm, nn.Tanh()]
            for layer in layers[1:]:
                modules += [layer, nn.ELU()]
            init_std = float(policy_kwargs.get("init_std", 0.5))
            min_std = float(policy_kwargs.get("min_std", 1e-6))
            return cls("mompo", nn.Sequential(*modules), _linear_from(state, "actor.mean_head"),
                       _linear_from(state, "actor.stddev_head"), observation_space, action_space,
                       std_scale=init_std / math.log(2.0), min_std=min_std, source=source)  # fmt: skip
        except KeyError as err:
            raise TeacherLoadError(f"{source}: the weights lack {err} expected for a {policy_name} teacher") from err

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
        if math.isfinite(self.clip_obs) or bool((self.obs_std != 1).any()):
            obs = ((obs - self.obs_mean) / self.obs_std).clamp(-self.clip_obs, self.clip_obs)
        hidden = self.encoder(obs.flatten(1))
        mean = self.mean_head(hidden)
        if self.kind == "sac":
            stddev = self.stddev_head(hidden).clamp(_SAC_LOG_STD_MIN, _SAC_LOG_STD_MAX).exp()
        elif self.kind == "gaussian":
            stddev = self.log_std.exp().expand_as(mean)
        else:
            stddev = F.softplus(self.stddev_head(hidden)) * self.std_scale + self.min_std
        return mean, stddev

    @th.no_grad()
    def log_prob(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """log pi_T(a | s): obs [B, ...], actions [B, D] or [N, B, D] in policy units -> [B] or [N, B]."""
        mean, stddev = self.distribution(obs)
        squeeze = actions.dim() == 2
        acts = actions.unsqueeze(0) if squeeze else actions
        if self.kind == "sac":
            eps = th.finfo(acts.dtype).eps
            clipped = acts.clamp(-1.0 + eps, 1.0 - eps)
            gaussian_actions = 0.5 * (clipped.log1p() - (-clipped).log1p())  # atanh, as SB3's TanhBijector.inverse
            out = gaussian_log_prob(gaussian_actions, mean, stddev) - th.log(1 - clipped.pow(2) + _TANH_EPS).sum(-1)
        else:
            out = gaussian_log_prob(acts, mean, stddev)
        return out.squeeze(0) if squeeze else out

    def env_to_policy_units(self, actions: th.Tensor) -> th.Tensor:
        if self.kind == "gaussian":
            return actions
        return 2.0 * (actions - self.action_low) / (self.action_high - self.action_low) - 1.0

    def log_prob_env(self, obs: th.Tensor, env_actions: th.Tensor) -> th.Tensor:
        """log-density of env-unit actions (up to the constant Jacobian of the [-1, 1] scaling)."""
        return self.log_prob(obs, self.env_to_policy_units(env_actions))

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
    def log_prob(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return th.where(self.selects_below(obs), self.below.log_prob(obs, actions), self.above.log_prob(obs, actions))

    def log_prob_env(self, obs: th.Tensor, env_actions: th.Tensor) -> th.Tensor:
        low = self.below.log_prob_env(obs, env_actions)
        high = self.above.log_prob_env(obs, env_actions)
        return th.where(self.selects_below(obs), low, high)

    def describe(self) -> dict[str, Any]:
        return {"kind": "switching", "feature_index": self.feature_index, "threshold": self.threshold,
                "below": self.below.describe(), "above": self.above.describe()}  # fmt: skip


class TeacherObjective(ValueObjective):
    """Value objective ``Q_T(s, a) = log pi_T(a | s)`` (``-log pi_T`` when epsilon < 0).

    The learner's sampled actions (normalised units of the learner's action space) are mapped
    to env units, then to the teacher's policy units. ``epsilon="learned"`` makes the bound a
    per-state output of the policy (see ``MOMPO(teacher_epsilon="learned")``).
    """

    allows_negative_epsilon = True  # a negative bound: "move away from this teacher"

    def __init__(self, name: str, teacher: Teacher | SwitchingTeacher, epsilon: float | str = 0.1) -> None:
        learned = isinstance(epsilon, str) and epsilon == "learned"
        if isinstance(epsilon, str) and not learned:
            raise ValueError(f"teacher epsilon must be a number or 'learned', got {epsilon!r}")
        super().__init__(name, 0.1 if learned else epsilon)
        self.learned = learned
        self.teacher = teacher
        self.action_low: th.Tensor | None = None
        self.action_high: th.Tensor | None = None

    @property
    def sign(self) -> float:
        return -1.0 if self.epsilon < 0 else 1.0

    @property
    def kl_bound(self) -> float:
        return abs(self.epsilon)

    def bind(self, observation_space: spaces.Space, action_space: spaces.Box) -> None:
        self.teacher.check_spaces(observation_space, action_space, self.name)
        self.action_low = th.as_tensor(action_space.low, dtype=th.float32)
        self.action_high = th.as_tensor(action_space.high, dtype=th.float32)

    def to(self, device) -> TeacherObjective:
        self.teacher.to(device)
        if self.action_low is not None:
            self.action_low, self.action_high = self.action_low.to(device), self.action_high.to(device)
        return self

    def q_values(self, observations: th.Tensor, actions: th.Tensor) -> th.Tensor:
        env_actions = self.action_low + 0.5 * (actions + 1.0) * (self.action_high - self.action_low)
        return self.sign * self.teacher.log_prob_env(observations, env_actions)

    def describe(self) -> dict[str, Any]:
        return {"class": "TeacherObjective", "name": self.name, "epsilon": "learned" if self.learned else self.epsilon,
                "teacher": self.teacher.describe()}  # fmt: skip


def build_teacher_objectives(teachers, teacher_epsilon) -> list[TeacherObjective]:
    """Teacher objectives from MOMPO's ``teachers`` / ``teacher_epsilon`` arguments."""
    if isinstance(teachers, dict):
        named = list(teachers.items())
    else:
        named = [(f"teacher_{i}", t) for i, t in enumerate(teachers)]
    if not named:
        return []
    if isinstance(teacher_epsilon, str) or np.isscalar(teacher_epsilon):
        bounds = [teacher_epsilon] * len(named)
    else:
        bounds = list(teacher_epsilon)
        if len(bounds) != len(named):
            raise ValueError(f"teacher_epsilon has {len(bounds)} bounds for {len(named)} teachers")
        if any(isinstance(b, str) for b in bounds) and not all(b == "learned" for b in bounds):
            raise ValueError("teacher_epsilon='learned' applies to all teachers at once; got a mix")
    objectives = []
    for (name, teacher), bound in zip(named, bounds, strict=True):
        if isinstance(teacher, (str, Path)):
            teacher = Teacher.load(teacher)
        if not isinstance(teacher, (Teacher, SwitchingTeacher)):
            raise TypeError(f"teacher {name!r} must be a Teacher, a SwitchingTeacher or a path, got {type(teacher).__name__}")
        objectives.append(TeacherObjective(name, teacher, bound))
    return objectives


__all__ = ["SwitchingTeacher", "Teacher", "TeacherLoadError", "TeacherObjective", "build_teacher_objectives"]
