"""A replay buffer with several reward streams (the env's reward and ``info["vector_reward"]``), n-step aware."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize


class MultiRewardReplayBuffer(ReplayBuffer):
    """Stores ``1 + n_vector_rewards`` reward columns per transition: column 0 the env's
    scalar reward, column i the entry i - 1 of ``info["vector_reward"]`` (mo-gymnasium's
    convention). Sampling returns ``rewards`` of shape [B, 1 + n_vector_rewards] and, for
    ``n_steps > 1``, n-step returns of every column with SB3's episode-end handling.
    """

    def __init__(self, *args: Any, n_vector_rewards: int = 0, n_steps: int = 1, gamma: float = 0.99, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if self.optimize_memory_usage:
            raise NotImplementedError("MultiRewardReplayBuffer does not support optimize_memory_usage=True")
        self.n_vector_rewards, self.n_steps, self.gamma = int(n_vector_rewards), int(n_steps), float(gamma)
        self.rewards = np.zeros((self.buffer_size, self.n_envs, 1 + self.n_vector_rewards), dtype=np.float32)

    def add(self, obs, next_obs, action, reward, done, infos: list[dict[str, Any]]) -> None:
        columns = np.zeros((self.n_envs, 1 + self.n_vector_rewards), dtype=np.float32)
        columns[:, 0] = np.asarray(reward, dtype=np.float32).reshape(self.n_envs)
        for env_index, info in enumerate(infos):
            vector = info.get("vector_reward")
            if vector is None:
                raise KeyError(
                    f"MOMPO has {self.n_vector_rewards} vector-reward objective(s) but env {env_index}'s info has no "
                    "'vector_reward' (mo-gymnasium's LinearReward wrapper provides it)"
                )
            vector = np.asarray(vector, dtype=np.float32).reshape(-1)
            if vector.shape[0] != self.n_vector_rewards:
                raise ValueError(
                    f"info['vector_reward'] of env {env_index} has length {vector.shape[0]}, "
                    f"expected {self.n_vector_rewards} (one per vector-reward objective)"
                )
            columns[env_index, 1:] = vector
        super().add(obs, next_obs, action, columns, done, infos)  # stores the [n_envs, R] columns

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> ReplayBufferSamples:
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))
        if self.n_steps == 1:
            dones = self.dones[batch_inds, env_indices] * (1 - self.timeouts[batch_inds, env_indices])
            # Box observations: _normalize_obs returns an array here (its dict branch is for dict spaces).
            data: tuple[np.ndarray, ...] = (
                cast(np.ndarray, self._normalize_obs(self.observations[batch_inds, env_indices, :], env)),
                self.actions[batch_inds, env_indices, :],
                cast(np.ndarray, self._normalize_obs(self.next_observations[batch_inds, env_indices, :], env)),
                dones.reshape(-1, 1),
                self._normalize_reward(self.rewards[batch_inds, env_indices], env),
            )
            return ReplayBufferSamples(*(self.to_torch(array) for array in data))
        # n-step: as SB3's NStepReplayBuffer, on every reward column.
        last_valid = self.pos - 1
        original_timeouts = self.timeouts[last_valid].copy()
        self.timeouts[last_valid] = np.logical_or(original_timeouts, np.logical_not(self.dones[last_valid]))
        indices = (batch_inds[:, None] + np.arange(self.n_steps)[None]) % self.buffer_size  # [B, n]
        rewards_seq = self._normalize_reward(self.rewards[indices, env_indices[:, None]], env)  # [B, n, R]
        ended = np.logical_or(self.dones[indices, env_indices[:, None]], self.timeouts[indices, env_indices[:, None]])
        end_index = np.where(ended.any(axis=1), ended.argmax(axis=1), self.n_steps - 1)  # [B]
        mask = np.arange(self.n_steps)[None] <= end_index[:, None]  # [B, n]
        discounts = self.gamma ** mask.sum(axis=1, keepdims=True).astype(np.float32)  # [B, 1]
        step_discounts = (self.gamma ** np.arange(self.n_steps, dtype=np.float32))[None, :, None]
        returns = (rewards_seq * step_discounts * mask[..., None]).sum(axis=1)  # [B, R]
        last = (batch_inds + end_index) % self.buffer_size
        next_dones = self.dones[last, env_indices] * (1.0 - self.timeouts[last, env_indices])
        self.timeouts[last_valid] = original_timeouts
        return ReplayBufferSamples(
            observations=self.to_torch(self._normalize_obs(self.observations[batch_inds, env_indices], env)),  # type: ignore[arg-type]
            actions=self.to_torch(self.actions[batch_inds, env_indices]),
            next_observations=self.to_torch(self._normalize_obs(self.next_observations[last, env_indices], env)),  # type: ignore[arg-type]
            dones=self.to_torch(next_dones[:, None].astype(np.float32)),
            rewards=self.to_torch(returns.astype(np.float32)),
            discounts=self.to_torch(discounts),
        )
