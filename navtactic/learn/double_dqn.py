"""Double DQN (van Hasselt, Guez and Silver 2016) as a subclass of SB3's ``DQN``, which has only the plain target.

The plain DQN target ``r + γ max_a Q_target(s', a)`` takes the maximum over estimates that carry noise, and so
overestimates; double DQN lets the online network pick the action and the target network value it:
``r + γ Q_target(s', argmax_a Q(s', a))``. Everything else (the replay buffer, n-step returns, the Huber loss,
gradient clipping, the target network's updates, exploration) is SB3's. The policy it trains is a ``DQN``
policy: it is saved and rebuilt as one.
"""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3 import DQN
from torch.nn import functional as F


class DoubleDQN(DQN):
    def next_values(self, next_observations: th.Tensor) -> th.Tensor:
        """The value of the next states, shaped ``(batch, 1)``: the target network's estimate of the action the
        online network rates best."""
        chosen = self.q_net(next_observations).argmax(dim=1, keepdim=True)
        return th.gather(self.q_net_target(next_observations), dim=1, index=chosen)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        losses = []
        for _ in range(gradient_steps):
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            discounts = data.discounts if data.discounts is not None else self.gamma
            with th.no_grad():
                target = data.rewards + (1 - data.dones) * discounts * self.next_values(data.next_observations)
            current = th.gather(self.q_net(data.observations), dim=1, index=data.actions.long())
            loss = F.smooth_l1_loss(current, target)
            losses.append(loss.item())
            self.policy.optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/loss", np.mean(losses))
