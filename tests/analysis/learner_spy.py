"""A learner wrapper for tests of the training loop: it records the joint actions chosen and learned."""

from __future__ import annotations


class LearnerSpy:
    """A learner that records what it chose and what it was told it did."""

    def __init__(self, learner) -> None:
        self._learner = learner
        self.chosen: list[tuple[int, ...]] = []
        self.learned: list[tuple[int, ...]] = []

    def act(self, state):
        decision = self._learner.act(state)
        self.chosen.append(tuple(decision.actions))
        return decision

    def learn(self, state, actions, reward, next_state, terminal):
        self.learned.append(tuple(actions))
        return self._learner.learn(state, actions, reward, next_state, terminal)
