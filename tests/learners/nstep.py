"""n-step SARSA in the chapter's shape (Exercise 3): update() after every step; the oldest
pending pair is updated once n rewards are in, every pending one when the episode ends."""

import numpy as np


class NStepSARSA:
    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.99, epsilon=0.1, n=3):
        self.n_actions, self.n = n_actions, n
        self.alpha, self.gamma, self.epsilon = alpha, gamma, epsilon
        self.Q = np.zeros((n_states, n_actions))
        self.pending = []

    def select_action(self, state):
        if np.random.random() < self.epsilon:
            return np.random.randint(self.n_actions)
        row = self.Q[state]
        return int(np.random.choice(np.flatnonzero(row == row.max())))

    def _flush_oldest(self, bootstrap):
        s, a, _ = self.pending[0]
        g = 0.0
        for k, (_, _, r) in enumerate(self.pending):
            g += self.gamma ** k * r
        g += self.gamma ** len(self.pending) * bootstrap
        self.Q[s, a] += self.alpha * (g - self.Q[s, a])
        self.pending.pop(0)

    def update(self, state, action, reward, next_state, next_action, done):
        self.pending.append((state, action, reward))
        if done:
            while self.pending:
                self._flush_oldest(0.0)
        elif len(self.pending) == self.n:
            self._flush_oldest(self.Q[next_state, next_action])
