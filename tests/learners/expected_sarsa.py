"""Expected SARSA, in the chapter's shape: the expectation written as the chapter writes
it (epsilon / n of the sum, plus 1 - epsilon of the greedy value)."""

import numpy as np


class ExpectedSARSA:
    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.99, epsilon=0.1,
                 epsilon_decay=1.0, epsilon_min=0.01):
        self.n_actions = n_actions
        self.alpha, self.gamma, self.epsilon = alpha, gamma, epsilon
        self.Q = np.zeros((n_states, n_actions))

    def select_action(self, state):
        if np.random.random() < self.epsilon:
            return np.random.randint(self.n_actions)
        row = self.Q[state]
        return int(np.random.choice(np.flatnonzero(row == row.max())))

    def update(self, state, action, reward, next_state, done):
        row = self.Q[next_state]
        mean_part = self.epsilon / self.n_actions * row.sum()
        expected = mean_part + (1 - self.epsilon) * row[np.argmax(row)]
        target = reward if done else reward + self.gamma * expected
        self.Q[state, action] += self.alpha * (target - self.Q[state, action])
