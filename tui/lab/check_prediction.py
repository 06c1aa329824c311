"""``tabrl-tui check FILE --against td-0`` (or ``td-lambda``): a learner's prediction
class against ours, step by step, on a random walk.

The learner's class keeps its estimates in ``self.V`` (one per state) and learns from
``update(state, reward, next_state, done)``: TD(0) (eq. 6.2), or TD(lambda) with
accumulating traces (its traces decay by gamma lambda, the state's rises by one, every
state moves by alpha delta e; the traces start again at zero after an episode's end). The
checker walks the walk's random policy itself (left and right alike, from its own seeded
generator), hands each transition to both, and compares V after every update; both start
from the same random values, the terminal states' too (an update that bootstraps where the
episode ended then shows). The first difference is said with the transition, the value
before, both results and our update written out with its numbers; where the learner's
result agrees, ours takes it over. Nothing here imports textual.
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np

from tui.lab.check import Difference, Report
from tui.lab.compare import ROUNDING
from tui.lab.learner import LearnerError, constructor_kwargs, guarded, run_file, split_target

#: what a learner's prediction class can be checked against, and its update in words
PREDICTORS = {
    "td-0": "V(s) <- V(s) + alpha [r + gamma V(s') - V(s)]; no bootstrap when done.",
    "td-lambda": ("e <- gamma lambda e; e(s) <- e(s) + 1;\ndelta = r + gamma V(s') - V(s) "
                  "(no bootstrap when done);\nV <- V + alpha delta e for every state; e <- 0 "
                  "after the episode's end."),
}


def load_predictor(text: str) -> tuple[type, Any]:
    """The prediction class of ``PATH[:Class]``: one with ``update`` taking (state, reward,
    next_state, done) (LearnerError for anything else)."""
    path, wanted = split_target(text)
    module = run_file(path, "your learner's class is in a .py file (tabrl-tui new-agent td-0 "
                            "starts one)", "tabrl_predictor")
    classes = {k: v for k, v in vars(module).items()
               if isinstance(v, type) and v.__module__ == module.__name__}
    if wanted is not None:
        if wanted not in classes:
            raise LearnerError(f"{path}: no class {wanted} in it (classes: "
                               f"{', '.join(classes) or 'none'})")
        found = [classes[wanted]]
    else:
        found = [c for c in classes.values() if callable(getattr(c, "update", None))]
    if len(found) != 1:
        names = ", ".join(c.__name__ for c in found) or "none with update"
        raise LearnerError(f"{path}: name the class to check: {path}:Class (classes: {names})")
    cls = found[0]
    try:
        update = cls.update  # type: ignore[attr-defined]
        params = [p for p in inspect.signature(update).parameters if p != "self"]
    except (TypeError, ValueError):
        raise LearnerError(f"{path}:{cls.__name__}: cannot read update's signature") from None
    if len(params) != 4:
        raise LearnerError(f"{path}:{cls.__name__}: a prediction class's update takes (state, "
                           f"reward, next_state, done), not ({', '.join(params)})")
    return cls, path


def check_predictor(target: str, against: str, env_name: str, options: dict[str, Any]
                    ) -> Report:
    """The check: ``options`` steps, seed, alpha, gamma, lam, atol (what ``tabrl-tui
    check`` runs in a child process: tui.lab.sandbox)."""
    import envs

    env = envs.make(env_name)
    walk = env.unwrapped
    if not isinstance(walk, envs.RandomWalkEnv):
        raise LearnerError(f"--env: a prediction class is checked on a random walk "
                           f"(random-walk, random-walk-19), not {env_name}")
    steps, seed = int(options.get("steps", 2000)), int(options.get("seed", 0))
    alpha, gamma = float(options.get("alpha", 0.5)), float(options.get("gamma", 0.9))
    lam = float(options.get("lam", 0.8)) if against == "td-lambda" else 0.0
    atol = float(options.get("atol", ROUNDING))
    cls, path = load_predictor(target)
    n = int(walk.nS)
    settings = {"alpha": alpha, "gamma": gamma, "lam": lam, "lambda_": lam}
    _, kwargs = constructor_kwargs(cls, settings, str(path))
    learner = guarded(str(path), path, "__init__", 0, lambda: cls(n, **kwargs))
    report = Report(str(target), against, env_name, 0)
    values = getattr(learner, "V", None)
    if not isinstance(values, np.ndarray) or values.shape != (n,):
        raise LearnerError(f"{path}: self.V must be a numpy array of {n} values (one per "
                           f"state of {env_name}), got "
                           f"{getattr(values, 'shape', type(values).__name__)}")
    seeds = np.random.SeedSequence(seed).spawn(2)
    rng = np.random.default_rng(seeds[0])
    start = np.random.default_rng(seeds[1]).uniform(-1.0, 0.0, n)
    learner.V[...] = start
    ours = start.copy()
    traces = np.zeros(n)
    layout = envs.layout(env)
    names = layout.state_names
    s, episode, t = walk.start_state, 0, 0
    for step in range(1, steps + 1):
        a = 1 if rng.random() < 0.5 else 0
        _, nxt, r, done = walk.P[s][a][0]
        before = ours.copy()
        bootstrap = 0.0 if done else gamma * ours[nxt]
        delta = r + bootstrap - ours[s]
        if against == "td-0":
            ours[s] += alpha * delta
            said = [f"V({names[s]}) <- {before[s]:.6g} + {alpha:g} x [{r:g} + "
                    f"{'0 (done)' if done else f'{gamma:g} x {before[nxt]:.6g}'} - "
                    f"{before[s]:.6g}] = {ours[s]:.6g}"]
        else:
            traces *= gamma * lam
            traces[s] += 1.0
            ours += alpha * delta * traces
            said = [f"delta = {r:g} + {'0 (done)' if done else f'{gamma:g} x {before[nxt]:.6g}'}"
                    f" - {before[s]:.6g} = {delta:.6g}; V += {alpha:g} x delta x e, e = "
                    + ", ".join(f"{names[k]} {traces[k]:.4g}" for k in np.flatnonzero(traces))]
        call = (int(s), float(r), int(nxt), bool(done))
        guarded(str(path), path, "update", step, lambda call=call: learner.update(*call))
        theirs = np.asarray(learner.V, dtype=float)
        if theirs.shape != (n,) or not np.isfinite(theirs).all():
            raise LearnerError(f"{path}: after update {step}, self.V is not {n} finite values")
        off = np.flatnonzero(~np.isclose(theirs, ours, rtol=0.0, atol=atol))
        if off.size:
            k = int(off[0])
            transition = (f"s={names[s]} r={r:g} s'={names[nxt]} done={done}")
            report.steps = step - 1
            report.difference = Difference(step, episode, t, transition, "V", f"({names[k]})",
                                           float(before[k]), float(ours[k]), float(theirs[k]),
                                           said)
            return report
        ours[...] = theirs  # (what agrees is taken over: no drift from the last bits)
        t += 1
        if done:
            traces[:] = 0.0
            s, episode, t = walk.start_state, episode + 1, 0
        else:
            s = nxt
    report.steps, report.episodes = steps, episode
    return report


TEMPLATE = '''"""My {title}: predicting the values of a fixed policy (Sutton & Barto {where}).

Check it against the lab's own:   tabrl-tui check my_td.py --against {name}
"""

import numpy as np


class My{cls}:
    """{title}: learns V, one value per state, from the transitions it is handed."""

    def __init__(self, n_states, alpha=0.1, gamma=1.0{extra}):
        self.n_states = n_states
        self.alpha = alpha
        self.gamma = gamma
        self.V = np.zeros(n_states)
{keeps}
    def update(self, state, reward, next_state, done):
        """{doc}"""
        raise NotImplementedError("write the {title} update here")
'''


def template(name: str) -> str:
    """The starting file for a prediction class (no solution in it)."""
    if name == "td-0":
        return TEMPLATE.format(title="TD(0)", where="6.1", name=name, cls="TD0", extra="",
                               keeps="", doc=PREDICTORS[name])
    doc = PREDICTORS[name].replace("\n", "\n        ")
    return TEMPLATE.format(title="TD(lambda)", where="12.2", name=name, cls="TDLambda",
                           extra=", lam=0.8",
                           keeps="        self.lam = lam\n"
                                 "        self.e = np.zeros(n_states)  # eligibility traces\n",
                           doc=doc)
