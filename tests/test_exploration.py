"""Exploration strategies and schedules."""

import math
import warnings

import numpy as np
import pytest

from agents import (
    BoltzmannExploration,
    ConstantSchedule,
    EpsilonGreedy,
    ExponentialSchedule,
    LinearSchedule,
    QTable,
    StepSchedule,
    UCBExploration,
    make_schedule,
)


def _frequencies(strategy: object, q: list[float], n: int = 4000, **kw: object) -> np.ndarray:
    counts = np.zeros(len(q))
    for _ in range(n):
        counts[strategy.select_action(np.array(q), **kw)] += 1  # type: ignore[attr-defined]
    return counts / n


def test_greedy_ties_break_uniformly() -> None:
    freq = _frequencies(EpsilonGreedy(0.0, seed=1), [1.0, 1.0, 0.0])
    assert freq[2] == 0.0
    assert 0.45 < freq[0] < 0.55


def test_epsilon_greedy_frequencies_match_its_policy() -> None:
    strategy = EpsilonGreedy(0.3, seed=2)
    q = [1.0, 2.0, 1.5, 0.5]
    probs = strategy.probabilities(np.array(q))
    np.testing.assert_allclose(probs, [0.075, 0.775, 0.075, 0.075])
    np.testing.assert_allclose(_frequencies(strategy, q, 20000), probs, atol=0.015)


def test_boltzmann_does_not_overflow_and_prefers_the_best() -> None:
    strategy = BoltzmannExploration(0.01, seed=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        probs = strategy.probabilities(np.array([1000.0, 1001.0, 999.0]))
        action = strategy.select_action(np.array([1e308, -1e308, 0.0]))
    assert probs.sum() == pytest.approx(1.0)
    assert probs[1] == pytest.approx(1.0)
    assert action == 0


def test_boltzmann_probabilities_are_the_softmax() -> None:
    q = np.array([1.0, 2.0, 1.5, 0.5])
    strategy = BoltzmannExploration(0.5, seed=4)
    expected = np.exp(q / 0.5) / np.exp(q / 0.5).sum()
    np.testing.assert_allclose(strategy.probabilities(q), expected)
    np.testing.assert_allclose(_frequencies(strategy, list(q), 20000), expected, atol=0.015)


def test_ucb_tries_unvisited_actions_first_then_uses_the_bonus() -> None:
    strategy = UCBExploration(2.0, seed=5)
    q = np.array([1.0, 2.0, 1.5, 0.5])
    assert strategy.select_action(q, visit_counts=np.array([3, 0, 2, 1]), total_steps=6) == 1
    counts = np.array([100, 50, 75, 25])
    t = 250
    bonus = q + 2.0 * np.sqrt(math.log(t) / counts)
    assert strategy.select_action(q, visit_counts=counts, total_steps=t) == int(np.argmax(bonus))


def test_strategies_reject_bad_parameters() -> None:
    with pytest.raises(ValueError, match=r"epsilon must be in \[0, 1\]"):
        EpsilonGreedy(1.5)
    with pytest.raises(ValueError, match="temperature"):
        BoltzmannExploration(0.0)
    with pytest.raises(ValueError, match="c must be"):
        UCBExploration(-1.0)


def test_schedules_follow_their_formulas_and_floors() -> None:
    assert [ConstantSchedule(0.3).value(t) for t in (0, 50)] == [0.3, 0.3]
    lin = LinearSchedule(1.0, minimum=0.1, rate=0.25)
    assert [lin.value(t) for t in range(6)] == pytest.approx([1.0, 0.75, 0.5, 0.25, 0.1, 0.1])
    exp = ExponentialSchedule(1.0, minimum=0.01, decay=0.5)
    assert [exp.value(t) for t in (0, 1, 2, 10)] == pytest.approx([1.0, 0.5, 0.25, 0.01])
    step = StepSchedule(1.0, minimum=0.0, k=10)
    assert [step.value(t) for t in (0, 10, 30)] == pytest.approx([1.0, 0.5, 0.25])
    assert make_schedule("step", 0.5, k=5).value(5) == pytest.approx(0.25)
    with pytest.raises(ValueError, match="unknown schedule"):
        make_schedule("cosine", 0.5)


def test_qtable_keeps_values_and_counts() -> None:
    table = QTable(16, 4, init_value=1.0, seed=0)
    assert table.table.shape == (16, 4) and table.get_max_value(3) == 1.0
    table.set_value(3, 2, 5.0)
    table.set_value(3, 2, 6.0)
    assert table.get_value(3, 2) == 6.0 and table.visit_counts[3, 2] == 2
    assert table.get_best_action(3) == 2
    values = table.get_action_values(3)
    values[0] = 99.0
    assert table.get_value(3, 0) == 1.0  # a copy
    picks = {table.get_best_action(0) for _ in range(100)}
    assert picks == {0, 1, 2, 3}  # ties broken at random
