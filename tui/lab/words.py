"""Words and numbers for one update and one pair: the inspector's and ``check``'s (no
textual: the checker writes the same formulas the app shows)."""

from __future__ import annotations

from agents.base import UpdateRecord
from envs.layout import Layout

SUBSCRIPTS = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
SUPERSCRIPTS = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def _num(x: float) -> str:
    text = f"{x:.2f}"
    return "0.00" if text == "-0.00" else text


def _paren(x: float) -> str:
    text = _num(x)
    return f"({text})" if text.startswith("-") else text


def glyph(layout: Layout, action: int | None) -> str:
    if action is None:
        return "·"
    return layout.action_glyphs[action] if action < len(layout.action_glyphs) else str(action)


def state_label(layout: Layout, state: int) -> str:
    """A state's name (maxbias's A), its (row,col) on a grid, else its number."""
    if layout.state_names:
        return layout.state_names[state]
    where = layout.position(state)
    return f"({where[0]},{where[1]})" if where is not None else str(state)


def act(layout: Layout, state: int, action: int | None) -> str:
    """An action as the grid or the table names it in ``state`` (maxbias: left in A, b3
    in B; a grid's arrow)."""
    if action is None:
        return "·"
    return layout.action_label(state, action)


def format_update(u: UpdateRecord, layout: Layout) -> tuple[str, str]:
    """The update as the book writes it, with the numbers the agent used: (the target,
    the TD error and the new value)."""
    table = f"Q{u.table}" if u.table else "Q"
    s = state_label(layout, u.state)
    pair = f"{table}({s},{act(layout, u.state, u.action)})"
    if u.kind == "yours":  # a learner's own class: what its update did to its table
        return (f"{pair} {_num(u.old_value)} → {_num(u.new_value)}  (your class's update; "
                f"r {_num(u.reward)}, s' {state_label(layout, u.next_state or 0)})", "")
    n = "" if u.steps == 1 else str(u.steps).translate(SUPERSCRIPTS)
    reward = "r" if u.steps == 1 else f"G{str(u.steps).translate(SUBSCRIPTS)}"
    if u.kind == "terminal" or u.next_state is None:
        target = f"target = {reward} = {_num(u.target)} (s' terminal)"
    else:
        ns = state_label(layout, u.next_state)
        if u.kind in ("max", "planned"):
            term = f"max Q({ns},·)"
        elif u.kind == "expected":
            term = f"Σ π(a'|{ns}) Q({ns},a')"
        elif u.kind == "double":
            other = "Q2" if u.table == 1 else "Q1"
            term = f"{other}({ns},{act(layout, u.next_state, u.next_action)} = argmax {table})"
        else:
            term = f"Q({ns},{act(layout, u.next_state, u.next_action)})"
        target = (f"target = {reward} + γ{n}·{term} = {_num(u.reward)} + {_num(u.discount)} × "
                  f"{_num(u.bootstrap)} = {_num(u.target)}")
    change = (f"δ = target − {pair} = {_num(u.target)} − {_paren(u.old_value)} = "
              f"{_num(u.td_error)}   {pair} ← {_num(u.old_value)} + {_num(u.alpha)} × "
              f"{_paren(u.td_error)} = {_num(u.new_value)}")
    if u.moved:  # a trace agent: every pair with a trace moved, by alpha delta e
        change = change.replace(f" × {_paren(u.td_error)} =", f" × e × {_paren(u.td_error)} =", 1)
        change += f"   traces moved {u.moved} pairs (the most by {_num(u.largest)})"
    return target, change
