"""SB3's SAC at MOMPO's update budget on humanoid-stand, logging its critic's soft Q (run 23's comparison).

Action repeat 2, one update per 2 agent steps, ``learning_starts=5000``, seed 0, SB3's defaults otherwise
(the "SAC (same update budget)" setting). Every 2,500 agent steps, on 1,024 replay transitions:
``q_mean`` = the lowest target critic's Q at (s', a' ~ pi(s')), what MOMPO logs as ``train/task/q_mean``;
``q_mean_s_a`` = the lowest online critic's Q at the stored (s, a); ``ent_coef``; ``entropy`` = -mean log pi(a'|s').

    MUJOCO_GL=egl python docs/results/humanoid-stand/scripts/sac_q_probe.py OUT.csv 70000
"""

import csv
import sys
import time

import gymnasium as gym
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback

import mompo_envs  # noqa: F401  (registers the ids)


class QLog(BaseCallback):
    def __init__(self, path: str) -> None:
        super().__init__()
        self.file = open(path, "w", newline="")  # noqa: SIM115 (open for the whole run)
        self.writer = csv.writer(self.file)
        self.writer.writerow(
            ["agent_steps", "updates", "wall_s", "q_mean", "q_mean_s_a", "ent_coef", "entropy", "ep_rew_mean"]
        )
        self.start = time.time()

    def _on_step(self) -> bool:
        m = self.model
        if m.num_timesteps % 2500 or m.num_timesteps <= m.learning_starts:
            return True
        data = m.replay_buffer.sample(1024)
        with th.no_grad():
            actions, log_prob = m.actor.action_log_prob(data.next_observations)
            q = th.cat(m.critic_target(data.next_observations, actions), dim=1).min(dim=1).values.mean().item()
            q_sa = th.cat(m.critic(data.observations, data.actions), dim=1).min(dim=1).values.mean().item()
        rewards = [info["r"] for info in m.ep_info_buffer]
        self.writer.writerow([m.num_timesteps, m._n_updates, round(time.time() - self.start, 1), q, q_sa,
                              th.exp(m.log_ent_coef.detach()).item(), -log_prob.mean().item(),
                              sum(rewards) / max(1, len(rewards))])  # fmt: skip
        self.file.flush()
        return True


if __name__ == "__main__":
    th.set_num_threads(1)
    env = gym.make("mompo/humanoid-stand-v0", action_repeat=2)
    model = SAC("MlpPolicy", env, train_freq=2, gradient_steps=1, learning_starts=5000, seed=0, verbose=0)
    model.learn(int(sys.argv[2]), callback=QLog(sys.argv[1]))
