"""SARSA written with Q-learning's target by mistake (the max over next actions, not the
action taken next): the mistake the app marks as "differs from SARSA at step N"."""

import numpy as np


class SarsaWithMax:
    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.99, epsilon=0.1):
        self.n_actions = n_actions
        self.alpha, self.gamma, self.epsilon = alpha, gamma, epsilon
        self.Q = np.zeros((n_states, n_actions))

    def select_action(self, state):
        if np.random.random() < self.epsilon:
            return np.random.randint(self.n_actions)
        row = self.Q[state]
        return int(np.random.choice(np.flatnonzero(row == row.max())))

    def update(self, state, action, reward, next_state, next_action, done):
        target = reward if done else reward + self.gamma * np.max(self.Q[next_state])
        self.Q[state, action] += self.alpha * (target - self.Q[state, action])
