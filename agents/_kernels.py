"""Compiled loops for the batch engine (numba; imported only when a batch runs).

The loop here is only the episode protocol: each algorithm's step is its function in
``agents/steps.py``, each rule one of ``agents/rules.py``, compiled from the source the
reference agents run as Python. The steps' primitives (``act``, ``update`` ...) are bound
here to functions on one run's arrays, and :func:`agents.rules.uniform` to an inline
SFC64 step (bit for bit numpy's ``Generator(SFC64)``). Each run carries two streams, the
agent's and the env's, as ``agents.train`` does: run r of a batch is ``agents.train(...,
seed=run_seed(seed, r))`` to the last bit.

Two things make it fast: every array is read through :func:`unowned` (no reference
counting in the loop), and :func:`kernel` compiles one copy of the loop per algorithm and
exploration strategy, with the other rules pruned; what makes it compile in seconds is
:mod:`agents._compiled`'s. Compiled kernels are kept in the user's cache folder, under a
digest of the code compiled into them (:mod:`agents._kernel_cache`).
"""

from __future__ import annotations

import types
from typing import Any

import numpy as np

from agents import _kernel_cache, steps
from agents._compiled import (  # (the kernel's namespace: every name its functions call)
    RULES,
    Run,
    _layer,
    _link,
    _lists,
    _outcome,
    _queue_build,
    _queue_pop,
    _row_sum,
    _unlink,
    _values,
    flat,
    jit,
    njit,
    unowned,
)

# (what the engine's users call here: the draw, compiling a kernel, a step's compile error)
from agents._compiled import StepCompileError as StepCompileError
from agents._compiled import optimised as optimised
from agents._compiled import prepare as prepare
from agents._compiled import sfc64_uniform as sfc64_uniform
from agents.codes import BOLTZMANN, EPSILON_GREEDY, UCB
from agents.steps import SECOND

_r = RULES
# every rule, compiled, under its own name here (the steps call them by these names)
globals().update({name: value for name, value in _r.items()
                  if isinstance(getattr(value, "py_func", None), types.FunctionType)})
# (the ones this module calls itself, named for the reader)
sample_index = _r["sample_index"]
normal = _r["normal"]
greedy = _r["greedy"]
argmax_ties = _r["argmax_ties"]
epsilon_greedy_known = _r["epsilon_greedy_known"]
epsilon_greedy = _r["epsilon_greedy"]
boltzmann = _r["boltzmann"]
ucb = _r["ucb"]
epsilon_greedy_policy = _r["epsilon_greedy_policy"]
boltzmann_policy = _r["boltzmann_policy"]
ucb_policy = _r["ucb_policy"]
expectation = _r["expectation"]
epsilon_greedy_expectation = _r["epsilon_greedy_expectation"]
step_size = _r["step_size"]
max_value = _r["max_value"]
td_update = _r["td_update"]
td_target = _r["td_target"]
model_learn = _r["model_learn"]
model_recall = _r["model_recall"]


#: what a kernel's algorithm keeps (its entry in agents.algorithms: two tables, a queue)
#: and its strategy: constants in each compiled copy (see kernel()); and the algorithm's
#: step (a function of agents.steps, compiled with the primitives below)
TWO_TABLES = False
QUEUED = False
KIND = EPSILON_GREEDY
STEP = steps.q_learning

# -- the steps' primitives (agents.steps says what each must do), on a Run -------------
# Templates: _make_kernel compiles each into every kernel's namespace, under these names.


def act(ctx: Any, s: int) -> int:
    total = 0
    if KIND == UCB:  # UCB's t, counted as it goes (the others are counted per episode)
        total = ctx.regs[0] + 1
        ctx.regs[0] = total
    values = _values(TWO_TABLES, ctx.q1, ctx.q2, s, ctx.both)
    # (a branch on the constant KIND, pruned before typing: one strategy compiled)
    if KIND == EPSILON_GREEDY:
        a = epsilon_greedy(values, ctx.valid[s], ctx.n_valid[s], ctx.param, ctx.rng)
    elif KIND == BOLTZMANN:
        a = boltzmann(values, ctx.valid[s], ctx.n_valid[s], ctx.param, ctx.scratch, ctx.rng)
    else:
        a = ucb(values, ctx.counts[s], ctx.valid[s], ctx.n_valid[s], total, ctx.c, ctx.scratch,
                ctx.rng)
    if ctx.track:
        ctx.counts[s, a] += 1
    return a


def act_known(ctx: Any, s: int, fresh: bool, best: float, ties: int, choice: int) -> int:
    if KIND == EPSILON_GREEDY and fresh:
        a = epsilon_greedy_known(ctx.q1[s], ctx.valid[s], ctx.n_valid[s], ctx.param, best,
                                 ties, choice, ctx.rng)
        if ctx.track:
            ctx.counts[s, a] += 1
        return a
    return act(ctx, s)


def row(ctx: Any, table: int, s: int) -> np.ndarray:
    return ctx.q2[s] if table == SECOND else ctx.q1[s]


def value(ctx: Any, table: int, s: int, a: int) -> float:
    return ctx.q2[s, a] if table == SECOND else ctx.q1[s, a]


def valid(ctx: Any, s: int) -> np.ndarray:
    return ctx.valid[s]


def n_valid(ctx: Any, s: int) -> int:
    return ctx.n_valid[s]


def gamma(ctx: Any) -> float:
    return ctx.gamma


def stream(ctx: Any) -> np.ndarray:
    return ctx.rng


def expected(ctx: Any, s: int) -> float:
    if KIND == EPSILON_GREEDY:
        return epsilon_greedy_expectation(ctx.q1[s], ctx.valid[s], ctx.n_valid[s], ctx.param)
    if KIND == BOLTZMANN:
        boltzmann_policy(ctx.q1[s], ctx.valid[s], ctx.n_valid[s], ctx.param, ctx.scratch)
    else:
        ucb_policy(ctx.q1[s], ctx.counts[s], ctx.valid[s], ctx.n_valid[s], ctx.regs[0] + 1,
                   ctx.c, ctx.scratch)
    return expectation(ctx.q1[s], ctx.scratch, ctx.valid[s], ctx.n_valid[s])


def chance(ctx: Any, s: int, a: int) -> float:
    if KIND == EPSILON_GREEDY:
        epsilon_greedy_policy(ctx.q1[s], ctx.valid[s], ctx.n_valid[s], ctx.param, ctx.scratch)
    elif KIND == BOLTZMANN:
        boltzmann_policy(ctx.q1[s], ctx.valid[s], ctx.n_valid[s], ctx.param, ctx.scratch)
    else:
        ucb_policy(ctx.q1[s], ctx.counts[s], ctx.valid[s], ctx.n_valid[s], ctx.regs[0] + 1,
                   ctx.c, ctx.scratch)
    return ctx.scratch[a]


def setting(ctx: Any, index: int) -> float:
    return ctx.extra[index]


def update(ctx: Any, table: int, s: int, a: int, reward: float, discount: float,
           bootstrap: float, how: int, s2: int, a2: int, steps: int) -> None:
    q = ctx.q2 if table == SECOND else ctx.q1
    n = ctx.updates[s, a] if ctx.counting else 0
    q[s, a] = td_update(q[s, a], td_target(reward, discount, bootstrap),
                        step_size(ctx.alpha, ctx.adaptive, n))
    if ctx.counting:
        ctx.updates[s, a] = n + 1


def ring(ctx: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return ctx.ring_s, ctx.ring_a, ctx.ring_r, ctx.ring_pos


def planning(ctx: Any) -> int:
    return ctx.planning


def valid_in(ctx: Any, s: int) -> np.ndarray:
    return ctx.valid[s]


def n_valid_in(ctx: Any, s: int) -> int:
    return ctx.n_valid[s]


def learn(ctx: Any, s: int, a: int, r: float, s2: int, term: bool) -> None:
    old = ctx.m_next[s, a]
    model_learn(ctx.m_next, ctx.m_reward, ctx.m_end, ctx.m_tried, ctx.m_order, ctx.m_regs,
                s, a, r, s2, term, ctx.valid[s], ctx.n_valid[s], ctx.every_action)
    if QUEUED and old != s2 + 1:  # (its predecessor lists)
        n_states = ctx.q1.shape[0]
        n_pairs = n_states * ctx.q1.shape[1]
        p = s * ctx.q1.shape[1] + a
        if old > 0:
            _unlink(ctx.pw, old - 1, p, n_states, n_pairs)
        _link(ctx.pw, s2, p, n_states, n_pairs)


def recall(ctx: Any) -> tuple[int, int, float, int, bool]:
    return model_recall(ctx.m_next, ctx.m_reward, ctx.m_end, ctx.m_tried, ctx.m_order,
                        ctx.m_regs, ctx.kappa, ctx.rng)


def alpha(ctx: Any) -> float:
    return ctx.alpha


def lam(ctx: Any) -> float:
    return ctx.lam


def replacing(ctx: Any) -> bool:
    return ctx.replacing


def trace(ctx: Any, s: int, a: int) -> float:
    return ctx.e[s, a]


def set_trace(ctx: Any, s: int, a: int, e: float) -> None:
    # the pairs with a trace are listed (e_pairs: [how many, then s * A + a each]), so
    # that sweep and decay visit those alone (a step sets only positive traces); once a
    # quarter of all pairs have one, to the episode's end, every pair is visited instead
    # ([-1]: a plain loop over the table is faster than one through the list then)
    traces = ctx.e
    pairs = ctx.e_pairs
    if pairs[0] >= 0 and traces[s, a] == 0.0 and e != 0.0:
        k = pairs[0] + 1
        if 4 * k > traces.shape[0] * traces.shape[1]:
            pairs[0] = -1
        else:
            pairs[k] = s * traces.shape[1] + a
            pairs[0] = k
    traces[s, a] = e


def decay(ctx: Any, factor: float) -> None:
    traces = ctx.e
    pairs = ctx.e_pairs
    if pairs[0] < 0:  # every pair (0 clears them, and the list starts again)
        for x in range(traces.shape[0]):
            for y in range(traces.shape[1]):
                traces[x, y] = 0.0 if factor == 0.0 else traces[x, y] * factor
        if factor == 0.0:
            pairs[0] = 0
        return
    n_actions = traces.shape[1]
    kept = 0
    for i in range(1, pairs[0] + 1):
        p = pairs[i]
        x = p // n_actions
        y = p - x * n_actions
        v = 0.0 if factor == 0.0 else traces[x, y] * factor
        traces[x, y] = v
        if v != 0.0:  # (a trace decayed to nothing leaves the list)
            kept += 1
            pairs[kept] = p
    pairs[0] = kept


def sweep(ctx: Any, s: int, a: int, reward: float, discount: float, bootstrap: float,
          how: int, s2: int, a2: int, step: float) -> None:
    q = ctx.q1
    traces = ctx.e
    pairs = ctx.e_pairs
    if pairs[0] < 0:  # (a pair without a trace gains step * 0: it stays as it is)
        for x in range(traces.shape[0]):
            for y in range(traces.shape[1]):
                q[x, y] = q[x, y] + step * traces[x, y]
    else:
        n_actions = traces.shape[1]
        for i in range(1, pairs[0] + 1):
            p = pairs[i]
            x = p // n_actions
            y = p - x * n_actions
            q[x, y] = q[x, y] + step * traces[x, y]
    if ctx.counting:
        ctx.updates[s, a] += 1


def shift(ctx: Any, s: int, a: int, amount: float) -> None:
    ctx.q1[s, a] += amount


def memo(ctx: Any) -> np.ndarray:
    return ctx.ring_r


def queue(ctx: Any, s: int, a: int, priority: float) -> bool:
    # rules.queue_push's rule, with the pair's block kept in step; without branches (on
    # the cliff about two offers in five raise a priority: no pattern to predict), an offer
    # at or below theta counting as 0, which no priority is below
    taken = priority > ctx.theta
    offer = priority if taken else 0.0
    key = ctx.pq
    p = np.uint64(s * ctx.q1.shape[1] + a)
    now = key[p]
    key[p] = offer if offer > now else now
    block = p >> np.uint64(ctx.pw[0])
    top = ctx.bmax[block]
    ctx.bmax[block] = offer if offer > top else top
    return taken


def dequeue(ctx: Any) -> tuple[int, int]:
    # rules.queue_pop's pair
    p = _queue_pop(ctx.pw, ctx.bmax, ctx.pq)
    if p < 0:
        return -1, -1
    n_states = ctx.q1.shape[0]
    n_actions = ctx.q1.shape[1]
    x = ctx.pw[np.uint64(_lists(n_states, n_states * n_actions)[3] + p)]
    return x, p - x * n_actions


def predicted(ctx: Any, s: int, a: int) -> tuple[float, int, bool]:
    # (the model read flat, at s A + a with the A of q1's rows: one offset for the
    # compiler to see, the same a step reads q1 at)
    p = np.uint64(s * ctx.q1.shape[1] + a)
    return ctx.flat_reward[p], ctx.flat_next[p] - 1, ctx.flat_end[p] == 1


def before(ctx: Any, s: int, after_s: int, after_a: int) -> tuple[int, int]:
    # the next in s's predecessor list (the reference scans the model in pair order: the
    # same pairs, another order, which the queue does not see)
    w = ctx.pw
    n_states = ctx.q1.shape[0]
    n_actions = ctx.q1.shape[1]
    head, nxt, _prv, states = _lists(n_states, n_states * n_actions)
    if after_a < 0:
        f = w[np.uint64(head + s)]
    else:
        f = w[np.uint64(nxt + after_s * n_actions + after_a)]
    if f == 0:
        return -1, -1
    x = w[np.uint64(states + f - 1)]
    return x, f - 1 - x * n_actions


def _run_batch(model: Any, settings: Any, tables: Any, work: Any, out: Any,
               stop: np.ndarray) -> None:
    """Every run of ``tables``, one after another (the engine gives each thread a slice of
    the runs), every episode of each: the episode protocol around the algorithm's
    ``STEP``, from the tables, counts, step totals and random streams passed in (left as
    each run finishes); results into ``out``. Releases the GIL. Setting ``stop[0]`` ends
    every run within about a thousand steps (results incomplete). A template:
    :func:`kernel` compiles a copy of it for each algorithm and strategy, with
    ``TWO_TABLES``, ``QUEUED``, ``KIND`` and ``STEP`` constants, so numba prunes the
    branches of the
    other rules before it types anything. (One function: a loop over runs calling one run
    compiled that run twice, once alone and once in the caller's code.)"""
    for run in range(tables.q1.shape[0]):
        double = TWO_TABLES
        limit = settings.limit
        valid = unowned(model.valid)
        n_valid = unowned(model.n_valid)
        noisy = model.noisy
        goal = unowned(model.goal)
        # the model's layer now: a map's timed changes switch layers on the env's step clock
        change_at = unowned(model.change_at)
        clock = settings.clock
        phase = 0
        while change_at[phase] >= 0 and change_at[phase] <= clock:
            phase += 1
        following = change_at[phase]
        (starts, start_cum, n_starts, cum, n_outcomes, next_states, rewards, reward_std,
         terminals) = _layer(model, phase)
        params = unowned(settings.params)
        q1 = unowned(tables.q1[run])
        q2 = unowned(tables.q2[run]) if double else q1
        agent = unowned(tables.agent_rng[run])
        env = unowned(tables.env_rng[run])
        both = unowned(work.both[run])
        ring_pos = unowned(work.ring_pos[run])
        # results through local unowned arrays too (a store into a named tuple's field made
        # inside a function inlined into a loop was lost: numba 0.68, found here)
        totals = unowned(tables.totals)
        regs = unowned(work.regs[run])
        regs[0] = totals[run]  # actions chosen so far: UCB's t, counted by act()
        chosen = 0  # ... or the actions chosen here, counted per episode: one per step
        returns = unowned(out.returns[run])
        lengths = unowned(out.lengths[run])
        successes = unowned(out.successes[run])
        greedy_returns = unowned(out.greedy)
        # a probed state (the measures action-share and value), per episode
        probe = settings.probe_state
        probe_action = settings.probe_action
        visits = unowned(out.visits[run])
        hits = unowned(out.hits[run])
        probe_values = unowned(out.values[run])
        counts = unowned(tables.counts[run])
        # Dyna's model, kept from episode to episode
        m_next = unowned(tables.m_next[run])
        m_reward = unowned(tables.m_reward[run])
        m_end = unowned(tables.m_end[run])
        m_tried = unowned(tables.m_tried[run])
        m_order = unowned(tables.m_order[run])
        m_regs = unowned(tables.m_regs[run])
        traces = unowned(tables.e[run])  # eligibility traces (cleared by the step as an episode ends)
        e_pairs = unowned(work.e_pairs[run])  # ... the pairs with one (none between episodes)
        e_pairs[0] = 0
        pq = unowned(tables.pq[run])  # prioritized sweeping's queue, kept from episode to episode
        pw = unowned(work.pw[run])  # ... its predecessor lists, built here
        bmax = unowned(work.bmax[run])  # ... and its blocks' largest priorities
        if QUEUED:
            _queue_build(pw, bmax, pq, m_next)
        key = flat(pq)  # (the same priorities, flat, for the queue)
        flat_next = flat(m_next)  # (the model, flat, for prioritized sweeping's predecessors)
        flat_reward = flat(m_reward)
        flat_end = flat(m_end)
        extra = unowned(settings.extra)  # (the algorithm's own settings: steps.setting)
        stopped = False  # (no early return: LLVM inlines this body into the loop over runs)
        for episode in range(params.shape[0]):
            if stop[0]:
                stopped = True
                break
            # (no control flow inside this call: with over 30 arguments Python builds a
            # tuple for it, and numba cannot follow a branch into that)
            track = KIND == UCB or settings.track_counts
            ctx = Run(q1, q2, unowned(tables.updates[run]), unowned(tables.counts[run]), valid,
                      n_valid, regs, unowned(work.scratch[run]), both, agent,
                      unowned(work.ring_s[run]), unowned(work.ring_a[run]),
                      unowned(work.ring_r[run]), ring_pos, settings.alpha, settings.adaptive,
                      settings.counting, track, settings.gamma,
                      settings.c, params[episode], m_next, m_reward, m_end, m_tried, m_order,
                      m_regs, settings.planning, settings.kappa, settings.every_action, traces,
                      settings.lam, settings.replacing, e_pairs, key, settings.theta, pw, bmax,
                      flat_next, flat_reward, flat_end, extra)
            if clock == following:  # a timed change, due as the episode starts
                phase += 1
                following = change_at[phase]
                (starts, start_cum, n_starts, cum, n_outcomes, next_states, rewards, reward_std,
                 terminals) = _layer(model, phase)
            s = starts[sample_index(start_cum, n_starts, env)]
            ring_pos[0] = 0
            ring_pos[1] = 0
            seen = 0
            taken = 0
            if probe >= 0:  # (the action counts are kept when probing: the visits are theirs)
                seen = -_row_sum(counts[probe])
                taken = -counts[probe, probe_action]
            a = act(ctx, s)
            g = 0.0
            t = 0
            term = False
            while True:
                if clock == following:  # a timed change: the new layer from this step on
                    phase += 1
                    following = change_at[phase]
                    (starts, start_cum, n_starts, cum, n_outcomes, next_states, rewards,
                     reward_std, terminals) = _layer(model, phase)
                clock += 1
                s2, r, term = _outcome(cum, n_outcomes, next_states, rewards, noisy, reward_std,
                                       terminals, s, a, env)
                t += 1
                g += r
                trunc = t == limit
                if (t & 1023) == 0 and not term and stop[0]:  # asked to stop (Ctrl-C), even
                    trunc = stopped = True  # mid-episode: it ends here, as a time limit ends it
                a = STEP(ctx, s, a, r, s2, term, trunc)
                s = s2
                if a < 0:
                    break
            returns[episode] = g
            lengths[episode] = t
            chosen += t  # the first action and one after every step but the last
            if probe >= 0:
                visits[episode] = seen + _row_sum(counts[probe])
                hits[episode] = taken + counts[probe, probe_action]
                best = max_value(_values(double, q1, q2, probe, both), valid[probe], n_valid[probe])
                probe_values[episode] = 0.5 * best if double else best
            successes[episode] = term and goal[s]
            if stopped:
                break
        totals[run] = regs[0] if KIND == UCB else totals[run] + chosen
        # the greedy policy's return after training
        acc = 0.0
        reached = 0
        reached_steps = 0
        loops = 0
        for _ in range(0 if stopped else settings.eval_episodes):
            s = starts[sample_index(start_cum, n_starts, env)]
            g = 0.0
            steps_taken = 0
            term = False
            for _t in range(settings.eval_limit):
                a = greedy(_values(double, q1, q2, s, both), valid[s], n_valid[s], agent)
                s2, r, term = _outcome(cum, n_outcomes, next_states, rewards, noisy, reward_std,
                                       terminals, s, a, env)
                g += r
                steps_taken += 1
                s = s2
                if term:
                    break
            acc += g
            if not term:
                loops += 1
            elif goal[s]:
                reached += 1
                reached_steps += steps_taken
        greedy_returns[run] = acc / max(settings.eval_episodes, 1)
        greedy_reached = unowned(out.greedy_reached)
        greedy_steps = unowned(out.greedy_steps)
        greedy_loops = unowned(out.greedy_loops)
        greedy_reached[run] = reached
        greedy_steps[run] = reached_steps
        greedy_loops[run] = loops


def _make_kernel(algorithm: int, kind: int) -> Any:
    namespace = dict(globals())
    from agents.algorithms import of_code

    entry = of_code(algorithm)

    def own(code: Any, name: str) -> Any:
        # each kernel's functions under names of their own: numba names a compiled
        # function by its qualified name and a counter of the process that compiled it, so
        # two kernels cached by two processes could both hold an "act$N", and the second
        # loaded would run the first one's (seen here: prioritized sweeping with
        # epsilon-greedy ran UCB's loop, and crashed)
        function = types.FunctionType(code, namespace, name)
        function.__qualname__ = f"{name}_{algorithm}_{kind}"
        return jit(function)

    # the steps' primitives as defined above, for one run's arrays; then every step (and
    # the steps' constants) in the same namespace, calling those
    for name in steps.PRIMITIVES:
        namespace[name] = own(globals()[name].__code__, name)
    for name, value in vars(steps).items():
        if isinstance(value, int) and name.isupper():
            namespace[name] = value
        elif isinstance(value, types.FunctionType) and value.__module__ == steps.__name__ \
                and name not in steps.PRIMITIVES:
            namespace[name] = own(value.__code__, name)
    step = entry.step
    if not entry.builtin:  # a learner's step: its own file's functions and names too
        for name, value in step.__globals__.items():
            if isinstance(value, types.FunctionType) and value.__module__ == step.__module__:
                namespace[name] = own(value.__code__, name)  # (its copy of a helper wins)
            elif name not in namespace and not name.startswith("__"):
                namespace[name] = value  # (its constants, math ...)
    namespace["STEP"] = namespace[step.__name__]
    # (after the steps' constants: DOUBLE there names Double Q's kind of bootstrap)
    namespace["TWO_TABLES"], namespace["QUEUED"] = entry.double, entry.queue
    namespace["KIND"] = kind
    # numba's disk cache names a function's entries by its qualified name: one per pair
    name = kernel_name(algorithm, kind)
    batch = types.FunctionType(_run_batch.__code__, namespace, name)
    batch.__qualname__ = name
    # (a learner's step is compiled in each process that runs it: never cached, its file
    # may change under the same name)
    dispatcher = njit(cache=_kernel_cache.cacheable() and entry.builtin, nogil=True,
                      error_model="numpy",
                      _nrt=False)(batch)
    _kernel_cache.keep_quietly(dispatcher)
    if not entry.builtin:
        dispatcher._tabrl_step = step  # (a compile that fails names its file and line)
    return dispatcher


def kernel_name(algorithm: int, kind: int) -> str:
    """A kernel's name (its function's, its files' in the cache, its noted compile time's)."""
    return f"run_batch_{int(algorithm)}_{int(kind)}"


_KERNELS: dict[tuple[int, int], Any] = {}


def kernel(algorithm: int, kind: int) -> Any:
    """The batch kernel of one algorithm and one exploration strategy.

    One compiled loop per pair: with the pair a constant, the loop holds only its own rule
    (with every rule behind a runtime switch, Q-learning on the cliff ran at 6.8e7 updates
    per second on two threads; alone, 9.0e7). numba caches each on disk, under its own
    name; :func:`prepare` compiles it (or loads it) for the arguments at hand."""
    key = (int(algorithm), int(kind))
    if key not in _KERNELS:
        _KERNELS[key] = _make_kernel(*key)
    return _KERNELS[key]


def on_disk(algorithm: int, kind: int) -> bool:
    """Whether that pair's kernel is in the disk cache (its first use here loads it)."""
    return _kernel_cache.on_disk(kernel(algorithm, kind))


def compiled(algorithm: int, kind: int) -> bool:
    """Whether that pair's kernel has been compiled or loaded in this process."""
    dispatcher = _KERNELS.get((int(algorithm), int(kind)))
    return dispatcher is not None and bool(dispatcher.signatures)
