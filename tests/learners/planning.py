"""Dyna-Q, Dyna-Q+ and prioritized sweeping in the chapter's shape (our own code). Planning
draws its pairs with self.pick(n), which check hands them; prioritized sweeping keeps its
priorities in self.queue, which check compares."""

import math

import numpy as np


class DynaQ:
    every_action = False

    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.95, epsilon=0.1,
                 planning_steps=5, kappa=0.0):
        self.n_actions = n_actions
        self.alpha, self.gamma, self.epsilon = alpha, gamma, epsilon
        self.planning_steps, self.kappa = planning_steps, kappa
        self.Q = np.zeros((n_states, n_actions))
        self.model = {}
        self.pairs = []
        self.tried = {}
        self.steps = 0
        self.pick = lambda n: int(np.random.randint(n))

    def select_action(self, state):
        if np.random.random() < self.epsilon:
            return np.random.randint(self.n_actions)
        row = self.Q[state]
        return int(np.random.choice(np.flatnonzero(row == row.max())))

    def _q_update(self, s, a, r, s2, done):
        target = r if done else r + self.gamma * self.Q[s2].max()
        self.Q[s, a] += self.alpha * (target - self.Q[s, a])

    def _learn(self, s, a, r, s2, done):
        if (s, a) not in self.model:
            if self.every_action:
                for b in range(self.n_actions):
                    self.pairs.append((s, b))
                    self.model[(s, b)] = (0.0, s, False)
                    self.tried[(s, b)] = 0
            else:
                self.pairs.append((s, a))
        self.model[(s, a)] = (r, s2, done)
        self.steps += 1
        self.tried[(s, a)] = self.steps

    def update(self, state, action, reward, next_state, done):
        self._q_update(state, action, reward, next_state, done)
        if self.planning_steps == 0:
            return
        self._learn(state, action, reward, next_state, done)
        for _ in range(self.planning_steps):
            s, a = self.pairs[self.pick(len(self.pairs))]
            r, s2, end = self.model[(s, a)]
            if self.kappa > 0:
                r += self.kappa * math.sqrt(self.steps - self.tried[(s, a)])
            self._q_update(s, a, r, s2, end)


class DynaQPlus(DynaQ):
    every_action = True

    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.95, epsilon=0.1,
                 planning_steps=5, kappa=1e-3):
        super().__init__(n_states, n_actions, alpha, gamma, epsilon, planning_steps, kappa)


class PrioritizedSweeping(DynaQ):
    def __init__(self, n_states, n_actions, alpha=0.1, gamma=0.95, epsilon=0.1,
                 planning_steps=5, theta=1e-4):
        super().__init__(n_states, n_actions, alpha, gamma, epsilon, planning_steps)
        self.theta = theta
        self.queue = np.zeros((n_states, n_actions))

    def _offer(self, s, a, priority):
        if priority > self.theta and priority > self.queue[s, a]:
            self.queue[s, a] = priority

    def update(self, state, action, reward, next_state, done):
        self._learn(state, action, reward, next_state, done)
        best = 0.0 if done else self.Q[next_state].max()
        self._offer(state, action, abs(reward + self.gamma * best - self.Q[state, action]))
        for _ in range(self.planning_steps):
            if not self.queue.any():
                break
            s, a = (int(x) for x in np.unravel_index(np.argmax(self.queue), self.queue.shape))
            self.queue[s, a] = 0.0
            r, s2, end = self.model[(s, a)]
            self._q_update(s, a, r, s2, end)
            here = self.Q[s].max()
            for (x, b) in sorted(self.model):
                r_xb, to, end_xb = self.model[(x, b)]
                if to == s:
                    target = r_xb if end_xb else r_xb + self.gamma * here
                    self._offer(x, b, abs(target - self.Q[x, b]))
