"""make_agent and parameter validation."""

import pytest

import agents
from agents import (
    BoltzmannExploration,
    DoubleQLearningAgent,
    ExpectedSARSAAgent,
    NStepSARSAAgent,
    QLearningAgent,
    SARSAAgent,
    UCBExploration,
    make_agent,
)


def test_every_name_makes_its_class() -> None:
    expected = {
        "q-learning": QLearningAgent, "sarsa": SARSAAgent, "expected-sarsa": ExpectedSARSAAgent,
        "double-q": DoubleQLearningAgent, "n-step-sarsa": NStepSARSAAgent,
        "dyna-q": agents.DynaQAgent, "dyna-q-plus": agents.DynaQPlusAgent,
        "prioritized-sweeping": agents.PrioritizedSweepingAgent,
        "sarsa-lambda": agents.SarsaLambdaAgent, "q-lambda": agents.QLambdaAgent,
        "true-online-sarsa": agents.TrueOnlineSarsaAgent, "tree-backup": agents.TreeBackupAgent,
        "q-sigma": agents.QSigmaAgent,
    }
    assert agents.agent_names() == list(expected) == [a.name for a in agents.ALGORITHMS]
    for name, cls in expected.items():
        assert type(make_agent(name, 5, 3, seed=0)) is cls


def test_exploration_by_name_and_object() -> None:
    agent = make_agent("sarsa", 5, 3, exploration="boltzmann", temperature=0.5)
    assert isinstance(agent.exploration, BoltzmannExploration)
    assert agent.exploration.temperature == 0.5
    assert agent.exploration_param == ("temperature", 0.5)
    agent = make_agent("q-learning", 5, 3, exploration=UCBExploration(1.0))
    assert agent.exploration_param is None
    with pytest.raises(AttributeError):
        _ = agent.epsilon
    assert make_agent("n-step-sarsa", 5, 3, n=4).n == 4  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"alpha": 0.0}, r"alpha must be in \(0, 1\] or 'adaptive'"),
        ({"alpha": 1.5}, r"alpha must be in \(0, 1\]"),
        ({"alpha": "fast"}, "alpha"),
        ({"gamma": -0.1}, r"gamma must be in \[0, 1\]"),
        ({"gamma": 1.01}, "gamma"),
        ({"epsilon": 2.0}, r"epsilon must be in \[0, 1\]"),
        ({"exploration": "boltzmann", "temperature": 0.0}, r"temperature must be in \(0, inf\)"),
        ({"exploration": "ucb", "c": -1.0}, r"c must be in \[0, inf\)"),
        ({"exploration": "greedyish"}, "unknown exploration"),
    ],
)
def test_bad_parameters_name_themselves(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make_agent("q-learning", 5, 3, **kwargs)


def test_bad_n_and_unknown_name() -> None:
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        make_agent("n-step-sarsa", 5, 3, n=0)
    with pytest.raises(ValueError, match="unknown agent 'monte-carlo'; valid: q-learning, sarsa"):
        make_agent("monte-carlo", 5, 3)


def test_alpha_adaptive_is_accepted() -> None:
    assert make_agent("sarsa", 5, 3, alpha="adaptive").alpha == "adaptive"
