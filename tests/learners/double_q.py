"""Double Q-learning in the chapter's shape (Exercise 2): two tables, a coin per update."""

import numpy as np


class DoubleQ:
    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.99, epsilon=0.1):
        self.n_actions = n_actions
        self.alpha, self.gamma, self.epsilon = alpha, gamma, epsilon
        self.Q1 = np.zeros((n_states, n_actions))
        self.Q2 = np.zeros((n_states, n_actions))

    def select_action(self, state):
        if np.random.random() < self.epsilon:
            return np.random.randint(self.n_actions)
        both = self.Q1[state] + self.Q2[state]
        return int(np.random.choice(np.flatnonzero(both == both.max())))

    def update(self, state, action, reward, next_state, done):
        if np.random.random() < 0.5:
            first, second = self.Q1, self.Q2
        else:
            first, second = self.Q2, self.Q1
        if done:
            target = reward
        else:
            best = int(np.argmax(first[next_state]))
            target = reward + self.gamma * second[next_state, best]
        first[state, action] += self.alpha * (target - first[state, action])
