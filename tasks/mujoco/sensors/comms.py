"""Communication between the robots: each robot broadcasts its pose estimate and what it senses.

The paper's robots "inquire the current positions and orientations of its peer robots via the wireless
Ethernet network" and "exchange [their] sensory information with [their] peers". The channel is ideal by
default (every message arrives in the same control step). Optionally a message is delivered ``delay`` control
steps after it was sent, and each (sender, receiver) delivery is lost with probability ``drop_prob``, drawn
from the random state the task passes in (the episode's own ``comms`` stream). A receiver keeps the newest
message it got from each peer, with its age in control steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from tasks.mujoco.validation import check_integer, check_number

__all__ = ["CommsConfig", "CommunicationChannel"]


@dataclass(frozen=True)
class CommsConfig:
    """Attributes:
    delay: Delivery delay [control steps], an integer >= 0.
    drop_prob: Probability that one delivery (sender -> receiver) is lost, in [0, 1).
    """

    delay: int = 0
    drop_prob: float = 0.0

    def __post_init__(self) -> None:
        check_integer("comms delay", self.delay, 0, " [control steps]")
        check_number("comms drop_prob", self.drop_prob, 0.0, 1.0, high_open=True)


class CommunicationChannel:
    """Broadcast channel between ``n_robots`` robots carrying fixed-size float messages.

    Args:
        n_robots: Number of robots.
        message_size: Length of one message vector.
        config: Delay and loss settings.
    """

    def __init__(self, n_robots: int, message_size: int, config: CommsConfig = CommsConfig()):
        self.n_robots = int(n_robots)
        self.message_size = int(message_size)
        self.config = config
        d = config.delay
        self._sent = np.zeros((d + 1, self.n_robots, self.message_size))  # ring buffer of broadcasts
        self._sent_step = np.full(d + 1, -1, dtype=np.int64)
        self.inbox = np.zeros((self.n_robots, self.n_robots, self.message_size))  # [receiver, sender]
        self.received_step = np.full((self.n_robots, self.n_robots), -1, dtype=np.int64)
        self.step_count = 0
        self.sent_count = 0
        self.dropped_count = 0
        self._others = [np.array([j for j in range(self.n_robots) if j != i], dtype=int)
                        for i in range(self.n_robots)]
        self._links = ~np.eye(self.n_robots, dtype=bool)
        self._all_others = np.array(self._others, dtype=int).reshape(self.n_robots, self.n_robots - 1)
        self._all_receivers = np.arange(self.n_robots)[:, None]
        self._link_receivers, self._link_senders = np.nonzero(self._links)  # every (receiver, sender) pair

    def reset(self) -> None:
        self._sent[:] = 0.0
        self._sent_step[:] = -1
        self.inbox[:] = 0.0
        self.received_step[:] = -1
        self.step_count = 0
        self.sent_count = 0
        self.dropped_count = 0

    def exchange(self, messages: np.ndarray, random_state: np.random.RandomState) -> None:
        """Broadcast one message per robot (n_robots, message_size) and deliver what is due this step."""
        d = self.config.delay
        slot = self.step_count % (d + 1)
        self._sent[slot] = messages
        self._sent_step[slot] = self.step_count
        due = (self.step_count - d) % (d + 1)
        if self._sent_step[due] == self.step_count - d:
            self.sent_count += len(self._link_receivers)
            if self.config.drop_prob > 0.0:
                deliver = self._links.copy()
                lost = random_state.uniform(size=(self.n_robots, self.n_robots)) < self.config.drop_prob
                self.dropped_count += int(np.count_nonzero(lost & deliver))
                deliver &= ~lost
                receivers, senders = np.nonzero(deliver)
            else:
                receivers, senders = self._link_receivers, self._link_senders
            self.inbox[receivers, senders] = self._sent[due][senders]
            self.received_step[receivers, senders] = self.step_count - d
        self.step_count += 1

    def exchange_all(self, messages: np.ndarray, random_state: np.random.RandomState) -> tuple[np.ndarray, np.ndarray]:
        """`exchange`, then `all_peers`. On an ideal channel (no delay, no loss) every receiver gets every
        message of this step, delivered in one compiled call (``_deliver_to_all``)."""
        if self.config.delay or self.config.drop_prob > 0.0:
            self.exchange(messages, random_state)
            return self.all_peers()
        peers, age = _deliver_to_all(messages, self._all_others, self.inbox, self.received_step, self.step_count)
        self._sent_step[0] = self.step_count
        self.sent_count += len(self._link_receivers)
        self.step_count += 1
        return peers, age

    def all_peers(self) -> tuple[np.ndarray, np.ndarray]:
        """`peers` for every receiver at once: messages (n, n - 1, message_size) and ages (n, n - 1)."""
        rows = self._all_others
        received = self.received_step[self._all_receivers, rows]
        age = np.subtract(float(self.step_count - 1), received)
        np.copyto(age, -1.0, where=received < 0)
        return self.inbox[self._all_receivers, rows], age

    def peers(self, receiver: int) -> tuple[np.ndarray, np.ndarray]:
        """Newest messages from the other robots (n_robots - 1, message_size) and their ages (n_robots - 1,).

        The age is in control steps since the message was sent; -1 for a peer never heard from (its message
        row is then zero).
        """
        others = self._others[receiver]
        received = self.received_step[receiver, others]
        age = np.where(received >= 0, self.step_count - 1 - received, -1).astype(float)
        return self.inbox[receiver, others], age


@njit(cache=True)
def _deliver_to_all(messages, others, inbox, received_step, step):
    """Ideal delivery of this step's messages (n, size) to every other robot (compiled): the inbox and the
    receive steps updated, and per receiver its peers' messages (n, n - 1, size) and their ages, all 0."""
    n, m = others.shape
    size = messages.shape[1]
    peers = np.empty((n, m, size))
    for i in range(n):
        for j in range(m):
            sender = others[i, j]
            for c in range(size):
                value = messages[sender, c]
                peers[i, j, c] = value
                inbox[i, sender, c] = value
            received_step[i, sender] = step
    return peers, np.zeros((n, m))
