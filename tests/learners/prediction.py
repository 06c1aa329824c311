"""Prediction classes as a learner writes them (V, update(state, reward, next_state, done)),
right and with the mistakes check must catch."""

import numpy as np


class TD0:
    def __init__(self, n_states, alpha=0.1, gamma=1.0):
        self.alpha, self.gamma = alpha, gamma
        self.V = np.zeros(n_states)

    def update(self, state, reward, next_state, done):
        target = reward + (0.0 if done else self.gamma * self.V[next_state])
        self.V[state] += self.alpha * (target - self.V[state])


class TD0Bootstraps(TD0):
    """Bootstraps on the terminal state's value (which check starts away from 0)."""

    def update(self, state, reward, next_state, done):
        target = reward + self.gamma * self.V[next_state]
        self.V[state] += self.alpha * (target - self.V[state])


class TDLambda:
    def __init__(self, n_states, alpha=0.1, gamma=1.0, lam=0.8):
        self.alpha, self.gamma, self.lam = alpha, gamma, lam
        self.V = np.zeros(n_states)
        self.e = np.zeros(n_states)

    def update(self, state, reward, next_state, done):
        self.e *= self.gamma * self.lam
        self.e[state] += 1.0
        delta = reward + (0.0 if done else self.gamma * self.V[next_state]) - self.V[state]
        self.V += self.alpha * delta * self.e
        if done:
            self.e[:] = 0.0


class TDLambdaKeepsTraces(TDLambda):
    """Forgets to clear its traces when an episode ends."""

    def update(self, state, reward, next_state, done):
        self.e *= self.gamma * self.lam
        self.e[state] += 1.0
        delta = reward + (0.0 if done else self.gamma * self.V[next_state]) - self.V[state]
        self.V += self.alpha * delta * self.e
