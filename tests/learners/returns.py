"""n-step tree backup and n-step Q(sigma) in the chapter's shape (our own code): the last
n steps pending, the oldest updated towards its return once n rewards are in."""

import numpy as np


class _Pending:
    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.99, epsilon=0.1, n=3,
                 sigma=0.5):
        self.n_actions, self.n, self.sigma = n_actions, n, sigma
        self.alpha, self.gamma, self.epsilon = alpha, gamma, epsilon
        self.Q = np.zeros((n_states, n_actions))
        self.pending = []

    def select_action(self, state):
        if np.random.random() < self.epsilon:
            return np.random.randint(self.n_actions)
        row = self.Q[state]
        return int(np.random.choice(np.flatnonzero(row == row.max())))

    def _pi(self, s):
        """The epsilon-greedy policy's probabilities in s."""
        row = self.Q[s]
        best = np.flatnonzero(row == row.max())
        p = np.full(self.n_actions, self.epsilon / self.n_actions)
        p[best] += (1.0 - self.epsilon) / best.size
        return p


class TreeBackup(_Pending):
    def _greedy(self, s):
        row = self.Q[s]
        best = np.flatnonzero(row == row.max())
        p = np.zeros(self.n_actions)
        p[best] = 1.0 / best.size
        return p

    def _return(self, next_state, done):
        g = self.pending[-1][2] + (0.0 if done else self.gamma * self.Q[next_state].max())
        for k in range(len(self.pending) - 1, 0, -1):
            s, a, _ = self.pending[k]
            p = self._greedy(s)
            rest = sum(p[b] * self.Q[s, b] for b in range(self.n_actions) if b != a)
            g = self.pending[k - 1][2] + self.gamma * (rest + p[a] * g)
        return g

    def update(self, state, action, reward, next_state, done):
        self.pending.append((state, action, reward))
        while self.pending and (len(self.pending) == self.n or done):
            s, a, _ = self.pending[0]
            self.Q[s, a] += self.alpha * (self._return(next_state, done) - self.Q[s, a])
            self.pending.pop(0)
            if not done:
                break


class QSigma(_Pending):
    def _return(self, next_state, next_action, done):
        steps = [(s, a) for s, a, _ in self.pending[1:]]
        if done:
            g = self.pending[-1][2]
            rewards = [r for _, _, r in self.pending[:-1]]
        else:
            g = self.Q[next_state, next_action]
            steps.append((next_state, next_action))
            rewards = [r for _, _, r in self.pending]
        for (s, a), r in zip(reversed(steps), reversed(rewards), strict=True):
            p = self._pi(s)
            weight = self.sigma + (1.0 - self.sigma) * p[a]
            g = r + self.gamma * (weight * (g - self.Q[s, a]) + p @ self.Q[s])
        return g

    def update(self, state, action, reward, next_state, next_action, done):
        self.pending.append((state, action, reward))
        while self.pending and (len(self.pending) == self.n or done):
            s, a, _ = self.pending[0]
            g = self._return(next_state, next_action, done)
            self.Q[s, a] += self.alpha * (g - self.Q[s, a])
            self.pending.pop(0)
            if not done:
                break
