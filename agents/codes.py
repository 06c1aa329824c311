"""The numbers the batch engine knows each exploration strategy by (an algorithm's kernel
number is its step's place in agents.algorithms.ENGINE_STEPS).

Here, apart from the compiled kernels, so that choosing a kernel (``agents.batch``) needs no
numba: ``_kernels.py`` compiles one loop per (algorithm, strategy) pair.
"""

from __future__ import annotations

EPSILON_GREEDY, BOLTZMANN, UCB = 0, 1, 2
