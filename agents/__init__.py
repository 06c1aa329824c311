"""Tabular TD control agents on numpy alone: Q-learning, SARSA, Expected SARSA,
Double Q-learning, n-step SARSA, n-step tree backup, n-step Q(sigma), SARSA(lambda),
Watkins's Q(lambda), true online SARSA(lambda), and the planners Dyna-Q, Dyna-Q+ and
prioritized sweeping, with epsilon-greedy, Boltzmann and UCB exploration; every algorithm
one entry of :mod:`agents.algorithms`."""

from __future__ import annotations

from agents.algorithms import ALGORITHMS, Algorithm, QSigmaAgent, TreeBackupAgent
from agents.base import StepOutcome, TDAgent, UpdateRecord
from agents.batch import BatchResult, run_batch, run_seed
from agents.double_q import DoubleQLearningAgent
from agents.dyna import DynaQAgent, DynaQPlusAgent, PrioritizedSweepingAgent
from agents.expected_sarsa import ExpectedSARSAAgent
from agents.exploration import (
    BoltzmannExploration,
    EpsilonGreedy,
    ExplorationStrategy,
    UCBExploration,
    greedy_actions,
    make_exploration,
)
from agents.factory import AGENTS, agent_names, make_agent, resolve_agent_name
from agents.nstep_sarsa import NStepSARSAAgent
from agents.planning import greedy_path, value_iteration
from agents.qlearning import QLearningAgent
from agents.qtable import QTable
from agents.rng import RandomStream
from agents.sarsa import SARSAAgent
from agents.schedules import (
    SCHEDULES,
    ConstantSchedule,
    ExponentialSchedule,
    LinearSchedule,
    Schedule,
    StepSchedule,
    make_schedule,
)
from agents.traces import QLambdaAgent, SarsaLambdaAgent, TrueOnlineSarsaAgent
from agents.training import StepRecord, TrainingResult, split_seed, stream, train

__all__ = [
    "AGENTS", "ALGORITHMS", "SCHEDULES", "Algorithm", "BatchResult", "BoltzmannExploration",
    "ConstantSchedule", "DoubleQLearningAgent", "DynaQAgent", "DynaQPlusAgent", "EpsilonGreedy",
    "ExpectedSARSAAgent", "ExplorationStrategy", "ExponentialSchedule", "LinearSchedule",
    "NStepSARSAAgent", "PrioritizedSweepingAgent", "QLambdaAgent", "QLearningAgent",
    "QSigmaAgent", "QTable", "RandomStream", "SARSAAgent", "SarsaLambdaAgent", "Schedule",
    "StepOutcome", "StepRecord", "StepSchedule", "TDAgent", "TrainingResult", "TreeBackupAgent",
    "TrueOnlineSarsaAgent", "UCBExploration", "UpdateRecord", "agent_names", "greedy_actions",
    "greedy_path", "make_agent", "make_exploration", "make_schedule", "resolve_agent_name",
    "run_batch", "run_seed", "split_seed", "stream", "train", "value_iteration",
]
