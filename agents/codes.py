"""The numbers the batch engine knows each algorithm and exploration strategy by.

Here, apart from the compiled kernels, so that choosing a kernel (``agents.batch``) needs no
numba: ``_kernels.py`` compiles one loop per (algorithm, strategy) pair of these codes.
"""

from __future__ import annotations

Q_LEARNING, SARSA, EXPECTED_SARSA, DOUBLE_Q, N_STEP_SARSA, DYNA_Q = 0, 1, 2, 3, 4, 5
SARSA_LAMBDA, Q_LAMBDA, TRUE_ONLINE_SARSA, PRIORITIZED_SWEEPING = 6, 7, 8, 9
EPSILON_GREEDY, BOLTZMANN, UCB = 0, 1, 2
