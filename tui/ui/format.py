"""Words and numbers for the inspector and the status line, from the agent's own records."""

from __future__ import annotations

import math

import numpy as np

from agents.base import UpdateRecord
from agents.planning import optimal_actions
from envs.layout import Layout
from tui.lab.simulation import Lane
from tui.lab.words import (  # noqa: F401  (the inspector's words, shared with check)
    SUBSCRIPTS,
    SUPERSCRIPTS,
    _num,
    _paren,
    act,
    format_update,
    glyph,
    state_label,
)


def terminal(layout: Layout, state: int) -> bool:
    """Whether the layout names no action in ``state`` (maxbias's end)."""
    return bool(layout.state_actions) and state < len(layout.state_actions) \
        and not layout.state_actions[state]


#: a state with more actions than this lists its best ones only (maxbias's B: 100)
CURSOR_ACTIONS = 9


def format_planned(plans: tuple[UpdateRecord, ...], layout: Layout) -> str:
    """A planner's last few planning updates, each as the pair and its new value, with the
    target it was moved to (``Q((0,2),→) 0.31 → 0.35 (target 0.47)``)."""
    return ";  ".join(
        f"Q({state_label(layout, u.state)},{act(layout, u.state, u.action)}) "
        f"{_num(u.old_value)} → {_num(u.new_value)} (target {_num(u.target)})" for u in plans)


def format_queued(lane: Lane) -> list[str]:
    """Prioritized sweeping's last real step and its queue, as two lines: where the real
    transition went (queued at |delta|, or not, against theta), how many predecessors
    joined, and the queue's length and head."""
    layout, agent = lane.layout, lane.agent
    offers = lane.queued or ()
    theta = float(getattr(agent, "theta", 0.0))
    lines = []
    if offers:
        s, a, priority, taken = offers[0]
        pair = f"{state_label(layout, s)} {act(layout, s, a)}"
        lines.append(f"real step    {pair} queued at |δ| {priority:.4g} (θ {theta:g})" if taken
                     else f"real step    {pair} not queued: |δ| {priority:.4g} is not above θ "
                          f"{theta:g} (the real step updates nothing itself)")
    queue = getattr(agent, "queue", None)
    if isinstance(queue, np.ndarray):
        joined = sum(1 for o in offers[1:] if o[3])
        head = agent.head()  # type: ignore[attr-defined]
        text = f"queue        {int((queue > 0).sum())} pairs"
        if head is not None:
            text += (f"; next {state_label(layout, head[0])} {act(layout, head[0], head[1])} "
                     f"at {head[2]:.4g} (★ on the model view)")
        if offers:
            text += f"; {joined} predecessors queued this step"
        lines.append(text)
    return lines


def format_cursor(lane: Lane, state: int, q_star: np.ndarray | None, label: str = "cursor") -> str:
    """Q-values, visits and greedy action of ``state`` (of many actions, the best few)."""
    layout, agent = lane.layout, lane.agent
    if terminal(layout, state):
        return f"{label} {state_label(layout, state)} s={state}: terminal (nothing is learnt here)"
    q = agent.Q[state]
    best = lane.greedy(state)
    visits = agent.visit_counts[state]
    seen = visits.sum() > 0
    mask = None if lane.action_mask is None else lane.action_mask[state]
    valid = list(range(layout.n_actions)) if mask is None else np.flatnonzero(mask).tolist()
    shown = valid
    more = ""
    if len(valid) > CURSOR_ACTIONS:
        shown = sorted(valid, key=lambda a: -q[a])[:CURSOR_ACTIONS - 1]
        more = f"  (+{len(valid) - len(shown)} more; the best shown)"
    parts = [f"{act(layout, state, a)} {q[a]:.2f}{'*' if seen and a in best else ''}"
             for a in shown]
    pos = layout.position(state)
    where = f"({pos[0]},{pos[1]})" if pos is not None else state_label(layout, state)
    counts = " / ".join(str(int(visits[a])) for a in shown) if not more else \
        f"{int(visits.sum())} in all"
    greedy = " ".join(act(layout, state, a) for a in best[:4]) if seen else "–"
    text = (f"{label} {where} s={state}  Q = {'  '.join(parts)}{more}   visits {counts}   "
            f"greedy {greedy}")
    if q_star is not None:
        text += "   optimal " + "".join(glyph(layout, a) for a in optimal_actions(q_star, state))
    return text


EIGHTHS = " ▏▎▍▌▋▊▉█"


def bar(fraction: float, width: int) -> str:
    """A horizontal bar ``width`` cells wide, filled to ``fraction`` in eighths of a cell."""
    eighths = round(max(0.0, min(1.0, fraction)) * width * 8)
    full, part = divmod(eighths, 8)
    text = "█" * full + (EIGHTHS[part] if part else "")
    return text.ljust(width)


def format_policy(lane: Lane, state: int, width: int = 100) -> str:
    """pi(a|s) of the behaviour policy in ``state``, each action a bar with its
    probability, under the exploration value now; for UCB also each action's bonus
    c sqrt(ln t / N(s, a)) (∞ untried) and the action the rule takes (◀)."""
    from agents.exploration import UCBExploration
    from agents.rules import ucb_bonus

    layout, agent = lane.layout, lane.agent
    if terminal(layout, state) or getattr(agent, "name", "") == "file":
        return ""  # (a learner's select_action keeps its probabilities to itself)
    mask = None if lane.action_mask is None else lane.action_mask[state]
    probs = agent.policy(state, mask)
    strategy = agent.exploration
    valid = list(range(layout.n_actions)) if mask is None else np.flatnonzero(mask).tolist()
    ucb = isinstance(strategy, UCBExploration)
    param = agent.exploration_param
    c = float(getattr(strategy, "c", 0.0))
    head = "π(·|s)" + (f" {'ε' if param[0] == 'epsilon' else 'τ'} {param[1]:.3f}" if param else
                       f" UCB c {c:g} t {agent.total_steps + 1}" if ucb else "")
    per = max(8, (width - len(head) - 2) // max(len(valid), 1))
    bar_width = max(1, min(8, per - (16 if ucb else 8)))
    parts = []
    for a in valid:
        text = f"{act(layout, state, a)} {probs[a]:.2f} {bar(probs[a], bar_width)}"
        if ucb:
            n = agent.action_counts[state, a]
            t = max(agent.total_steps + 1, 1)
            bonus = "∞" if n == 0 else f"{ucb_bonus(math.log(t), int(n), c):.2f}"
            text += f" +{bonus}" + ("◀" if probs[a] == max(probs) else "")
        parts.append(text)
    return head + "  " + " ".join(parts)


def format_move(lane: Lane) -> str:
    """For stochastic envs: the move the agent chose beside the one that happened."""
    record = lane.last
    if record is None or not lane.layout.slippery or not lane.layout.is_grid:
        return ""
    intended = glyph(lane.layout, record.action)
    actual = lane.layout.actual_move(record.state, record.next_state)
    return f"intended {intended} actual {actual}"


def exploration_text(lane: Lane) -> str:
    param = lane.agent.exploration_param
    if param is None:
        return lane.agent.exploration.describe()
    name, value = param
    return f"{'ε' if name == 'epsilon' else 'τ'} {value:.3f}"


def lane_title(lane: Lane, width: int | None = None) -> str:
    """Label, step size, discount and the exploration value now; where ``width`` is too
    narrow for all of it, α and γ give way first (the label names what differs, and the
    exploration value is the one that changes as it learns)."""
    agent = lane.agent
    if lane.failed is not None:
        return f"{lane.label} · ✗ stopped (its code failed)"
    if getattr(agent, "name", "") == "file":  # a learner's own agent
        return f"{lane.label} · " + learner_verdict(lane)
    alpha = "adaptive" if agent.alpha == "adaptive" else f"{agent.alpha:.2f}"
    full = f"{lane.label} · α {alpha} γ {agent.gamma:.2f} {exploration_text(lane)}"
    if width is None or len(full) <= width:
        return full
    return f"{lane.label} · {exploration_text(lane)}"


def learner_verdict(lane: Lane) -> str:
    """How a learner's own agent compares with ours: "differs at step N", "as SARSA so
    far", or nothing to compare with."""
    agent = lane.agent
    against = lane.spec.compare
    if against is None:
        return "your code (no agent of its algorithm beside it to compare with)"
    name = agents_label(against)
    differs = getattr(agent, "differs", None)
    if differs is not None:
        return f"✗ differs from {name} at step {differs[0]:,}"
    return f"✓ as {name} so far ({getattr(agent, '_steps_seen', 0):,} steps)"


def agents_label(algorithm: str) -> str:
    import agents

    return agents.AGENTS[algorithm].label


def format_differs(lane: Lane) -> list[str]:
    """A learner's agent's first step that parted from ours: both updates side by side."""
    differs = getattr(lane.agent, "differs", None)
    if differs is None:
        return []
    step, ours, theirs = differs
    name = agents_label(lane.spec.compare) if lane.spec.compare else "our agent"
    lines = [f"differs      at step {step:,}, {name}'s update of the same transition and yours:"]
    for u in ours:
        target, change = format_update(u, lane.layout)
        lines.append(f"  ours        {target}")
        if change:
            lines.append(f"              {change}")
    if not ours:
        lines.append("  ours        (no update of one table alone fits: see tabrl-tui check)")
    for u in theirs:
        lines.append(f"  yours       {format_update(u, lane.layout)[0]}")
    if not theirs:
        lines.append("  yours       (your update changed nothing)")
    return lines


def lane_stats(lane: Lane, width: int = 80, short: bool | None = None) -> str:
    """Episode, step, return so far, last return and total steps; the short form where
    ``short`` says so (by default: where the long one is wider than ``width``)."""
    last_return = lane.history.last_return
    last = "–" if last_return is None else amount(last_return)
    now = amount(lane.episode_return)
    text = (f"episode {lane.episode} · step {lane.t} · return {now}"
            f" · last {last} · steps {lane.total_steps}")
    if short if short is not None else len(text) > width:
        text = f"ep {lane.episode} · t {lane.t} · G {now} · last {last}"
    return text


def amount(x: float) -> str:
    """A return as it reads best: whole where it is (-13), else three significant digits
    (maxbias's -0.317), never "-0"."""
    if float(x).is_integer() or abs(x) >= 1000:
        text = f"{x:.0f}"
    else:
        text = f"{x:.3g}"
    return "0" if text in ("-0", "-0.0") else text


def stats_short(panels: list[tuple[Lane, int]]) -> bool:
    """Whether the panels' stats lines take the short form, all of them alike: when one
    panel's long form does not fit its ``width``."""
    return any(len(lane_stats(lane, 10**9)) > width for lane, width in panels)
