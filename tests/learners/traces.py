"""SARSA(lambda), Watkins's Q(lambda) and true online SARSA(lambda), in the chapter's shape
(our own code): each keeps its eligibility traces in self.E, which check compares."""

import numpy as np


class _Tabular:
    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.99, epsilon=0.1, lam=0.9,
                 trace="replacing"):
        self.n_actions = n_actions
        self.alpha, self.gamma, self.epsilon, self.lam, self.trace = (
            alpha, gamma, epsilon, lam, trace)
        self.Q = np.zeros((n_states, n_actions))
        self.E = np.zeros((n_states, n_actions))

    def select_action(self, state):
        if np.random.random() < self.epsilon:
            return np.random.randint(self.n_actions)
        row = self.Q[state]
        return int(np.random.choice(np.flatnonzero(row == row.max())))

    def _bump(self, state, action):
        self.E[state, action] = 1.0 if self.trace == "replacing" else self.E[state, action] + 1


class SarsaLambda(_Tabular):
    def update(self, state, action, reward, next_state, next_action, done):
        target = reward if done else reward + self.gamma * self.Q[next_state, next_action]
        delta = target - self.Q[state, action]
        self._bump(state, action)
        self.Q += self.alpha * delta * self.E
        self.E *= 0.0 if done else self.gamma * self.lam


class QLambda(_Tabular):
    def update(self, state, action, reward, next_state, next_action, done):
        best = 0.0 if done else self.Q[next_state].max()
        greedy = not done and self.Q[next_state, next_action] == best  # (before the update)
        delta = reward + (0.0 if done else self.gamma * best) - self.Q[state, action]
        self._bump(state, action)
        self.Q += self.alpha * delta * self.E
        self.E *= self.gamma * self.lam if greedy else 0.0


class TrueOnline(_Tabular):
    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.99, epsilon=0.1, lam=0.9):
        super().__init__(n_states, n_actions, alpha, gamma, epsilon, lam)
        self.q_old = 0.0

    def update(self, state, action, reward, next_state, next_action, done):
        q = self.Q[state, action]
        q_next = 0.0 if done else self.Q[next_state, next_action]
        delta = reward + (0.0 if done else self.gamma) * q_next - q
        decay = self.gamma * self.lam
        e0 = self.E[state, action]
        self.E *= decay
        self.E[state, action] += 1.0 - self.alpha * decay * e0
        self.Q += self.alpha * (delta + q - self.q_old) * self.E
        self.Q[state, action] -= self.alpha * (q - self.q_old)
        self.q_old = q_next
        if done:
            self.E[...] = 0.0
            self.q_old = 0.0
