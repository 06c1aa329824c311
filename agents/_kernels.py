"""Compiled loops for the batch engine (numba; imported only when a batch runs).

The loop here is only the episode protocol: each algorithm's step is its function in
``agents/steps.py`` and every rule (acting, the updates, sampling the env) a function of
``agents/rules.py``, compiled from the same source the reference agents run as Python.
The steps' primitives (``act``, ``update`` ...) are bound here to functions on one run's
arrays, and :func:`agents.rules.uniform` to an inline SFC64 step (bit for bit numpy's
``Generator(SFC64)``). Each run carries two streams, the agent's and the env's, exactly
as ``agents.train`` does, so run r of a batch is ``agents.train(..., seed=run_seed(seed,
r))`` to the last bit.

Two things make it fast: every array is read through :func:`unowned` (no reference
counting in the loop), and :func:`kernel` compiles one copy of the loop per algorithm and
exploration strategy, with the other rules pruned. Four make it compile in seconds (one
kernel 7 s here, against 52 s before them; ``benchmarks/bench_compile.py``): every
function is compiled once as a function of its own and marked for LLVM to inline
(:data:`INLINE`: numba's own inlining copied each callee's IR at every call, with its
callees', 356 times a kernel), without the wrappers Python would need to call it; the runs
are shared among threads in Python (numba's ``parallel`` compiled the loop twice: once
for its parallel region); the choice of strategy is a branch on a constant the compiler
prunes before it types anything; and LLVM optimises at level 1 (:func:`optimised`:
faster to compile than level 3, and here as fast to run, or faster).

Compiled kernels are kept in the user's cache folder, under a digest of this file,
``steps.py`` and ``rules.py`` (:mod:`agents._kernel_cache`): compiled once per user and
version of the code.
"""

from __future__ import annotations

import contextlib
import os
import types
from collections import namedtuple
from collections.abc import Iterator
from typing import Any

import numba
import numba.extending
import numpy as np
from numba import types as nbtypes

from agents import _kernel_cache, rules, steps
from agents.codes import BOLTZMANN, EPSILON_GREEDY, UCB
from agents.steps import SECOND

# (numba's own type hints know neither the options a kernel's functions are compiled with
# nor how an intrinsic is called: both are taken as they are)
njit: Any = numba.njit
intrinsic: Any = numba.extending.intrinsic

#: how every function of a kernel is compiled: alone, once, and inlined by LLVM where it
#: is called (an alwaysinline function); no wrapper, since only compiled code calls it
INLINE: dict[str, Any] = dict(forceinline=True, error_model="numpy", no_cpython_wrapper=True,
              no_cfunc_wrapper=True, _nrt=False)
#: a tiny function (a field read, a product) is inlined by numba itself instead: its IR is a
#: few statements, cheaper to copy where it is called than a compile of its own (~50 ms)
TINY: dict[str, Any] = dict(inline="always", error_model="numpy", _nrt=False)


def jit(function: Any) -> Any:
    """``function`` compiled as a kernel's functions are: TINY where it is a few
    instructions without a loop, else INLINE."""
    import dis

    code = function.__code__
    looping = any(op.opname in ("FOR_ITER", "JUMP_BACKWARD") for op in dis.get_instructions(code))
    tiny = len(code.co_code) <= 80 and not looping and os.environ.get("TABRL_TINY", "1") == "1"
    return njit(**(TINY if tiny else INLINE))(function)


#: LLVM's optimisation level for the kernels (numba's default is 3; TABRL_OPT sets another)
OPT_LEVEL = int(os.environ.get("TABRL_OPT", "1")) if os.environ.get("TABRL_OPT", "1").isdigit() \
    else 1

_kernel_cache.install()  # compiled kernels are cached per user, by a digest of this code


@contextlib.contextmanager
def optimised(level: int | None = None) -> Iterator[None]:
    """Compile at LLVM optimisation ``level`` (default :data:`OPT_LEVEL`) in the block
    (numba reads its level each time it builds a pass pipeline; the process's own level is
    put back after)."""
    config: Any = numba.config
    kept = config.OPT
    config.OPT = type(kept)(OPT_LEVEL if level is None else level)
    try:
        yield
    finally:
        config.OPT = kept


_TO_UNIT = 1.0 / 9007199254740992.0  # 2**-53, as numpy's random() turns 64 bits into a double


@njit(forceinline=True, error_model="numpy", _nrt=False)  # (callable from Python: the tests check it)
def sfc64_uniform(state: np.ndarray) -> float:
    """numpy's SFC64 step and ``Generator.random()``'s conversion, on a 4-word state."""
    a = state[0]
    b = state[1]
    c = state[2]
    w = state[3]
    tmp = a + b + w
    state[3] = w + np.uint64(1)
    state[0] = b ^ (b >> np.uint64(11))
    state[1] = c + (c << np.uint64(3))
    state[2] = ((c << np.uint64(24)) | (c >> np.uint64(40))) + tmp
    return float(tmp >> np.uint64(11)) * _TO_UNIT


def _bare(context: Any, builder: Any, array_type: Any, value: Any, out_type: Any,
          flat: bool) -> Any:
    """An array struct of ``out_type`` over ``value``'s memory with no owner (meminfo and
    parent null: nothing to count), ``flat`` as one dimension of all its items."""
    from numba.core import cgutils

    ary = context.make_array(array_type)(context, builder, value)
    out = context.make_array(out_type)(context, builder)
    if flat:
        shape, strides = [ary.nitems], [ary.itemsize]
    else:
        shape = cgutils.unpack_tuple(builder, ary.shape)
        strides = cgutils.unpack_tuple(builder, ary.strides)
    context.populate_array(out, data=ary.data, shape=shape, strides=strides,
                           itemsize=ary.itemsize, meminfo=None)
    return out._getvalue()


@intrinsic
def flat(typingctx: Any, array: Any) -> Any:
    """The same (C-contiguous) memory as a one-dimensional array that owns nothing."""
    out = nbtypes.Array(array.dtype, 1, "C")

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return _bare(context, builder, sig.args[0], args[0], out, True)

    return out(array), codegen


@intrinsic
def unowned(typingctx: Any, array: Any) -> Any:
    """The same (C-contiguous) memory as an array that owns nothing.

    Every array numba passes to a rule, and every row view (``q1[s]``), has its reference
    count raised and lowered, atomically, and numba cannot prune those pairs around a rule
    with loops and branches: on this loop they cost more than half the time (37M against
    86M updates per second, Q-learning on the cliff, one thread). An array with no owner
    has no count to change. The memory stays owned by the caller's arrays, alive until
    the kernel returns. (An intrinsic: its code is written in place, nothing to compile.)"""
    out = nbtypes.Array(array.dtype, array.ndim, "C")

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return _bare(context, builder, sig.args[0], args[0], out, False)

    return out(array), codegen


def _compile_rules() -> dict[str, Any]:
    """Every function of agents.rules, jitted against each other and the SFC64 draw."""
    namespace: dict[str, Any] = dict(vars(rules))
    namespace["uniform"] = sfc64_uniform
    for name, value in vars(rules).items():
        if isinstance(value, types.FunctionType) and value.__module__ == rules.__name__ \
                and name != "uniform":
            copy = types.FunctionType(value.__code__, namespace, name, value.__defaults__,
                                      value.__closure__)
            namespace[name] = jit(copy)
    return namespace


_r = _compile_rules()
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


@njit(**INLINE)
def _row_sum(row: np.ndarray) -> int:
    total = 0
    for a in range(row.shape[0]):
        total += row[a]
    return total


@njit(**INLINE)
def _outcome(cum: np.ndarray, n_outcomes: np.ndarray, next_states: np.ndarray,
             rewards: np.ndarray, noisy: bool, reward_std: np.ndarray, terminals: np.ndarray,
             s: int, a: int, env: np.ndarray) -> tuple[int, float, bool]:
    """One transition drawn from the model with the env's stream: (s', r, terminated)."""
    k = sample_index(cum[s, a], n_outcomes[s, a], env)
    r = rewards[s, a, k]
    if noisy and reward_std[s, a, k] > 0.0:
        r += reward_std[s, a, k] * normal(env)
    return next_states[s, a, k], r, terminals[s, a, k]


@njit(**TINY)
def _values(double: bool, q1: np.ndarray, q2: np.ndarray, s: int, both: np.ndarray) -> np.ndarray:
    """What the behaviour policy acts on: Q(s, ·), or Q1(s, ·) + Q2(s, ·) for Double Q."""
    if not double:
        return q1[s]
    for b in range(both.shape[0]):
        both[b] = q1[s, b] + q2[s, b]
    return both


@njit(**INLINE)
def _layer(model: Any, phase: int) -> tuple[Any, ...]:
    """The model's layer ``phase`` (a map's grid between two timed changes), as the arrays
    the loop samples from."""
    std = model.reward_std[phase if model.noisy else 0]
    return (unowned(model.start_states[phase]), unowned(model.start_cum[phase]),
            model.n_starts[phase], unowned(model.cum[phase]), unowned(model.n_outcomes[phase]),
            unowned(model.next_states[phase]), unowned(model.rewards[phase]), unowned(std),
            unowned(model.terminals[phase]))


# -- prioritized sweeping's queue and predecessors, as the engine keeps them ----------------
# The reference agent pops by scanning the (S, A) priorities for the largest (the first in
# state, then action order among equals: rules.queue_pop) and finds predecessors by a scan
# of the model. The engine pops the same pair with the priorities cut into blocks of
# 2^shift consecutive pairs (2^shift at least the square root of S A), each block's
# largest priority kept (``bmax``): an offer raises at most one pair and its block's
# largest, without a branch (no order to restore: on the cliff a step makes about five
# offers to one pop, and a heap spent most of a step restoring its order), and a pop scans
# the blocks' largest for the first block holding the largest of all, that block for its
# first pair at it, then the block again for its new largest. Each state's predecessors
# are kept in a list. Both are rebuilt from the priorities and the model at each call;
# ``pw`` holds [shift | each state's first predecessor + 1 | next + 1 | previous + 1 |
# each pair's state (no division to find it)]. The order in which a step offers pairs to
# the queue does not change it (a pair keeps the larger offer), so the lists need no
# order. Indices the compiler cannot prove non-negative are made unsigned here (numba
# computes a wraparound for a signed one: in the predecessor loop that was a tenth of
# the step).


@njit(**INLINE)
def _lists(n_states: int, n_pairs: int) -> tuple[int, int, int, int]:
    """Where the predecessor lists sit in ``pw``: (heads, nexts, previous, states)."""
    return 1, 1 + n_states, 1 + n_states + n_pairs, 1 + n_states + 2 * n_pairs


@njit(**INLINE)
def _link(w: np.ndarray, s: int, p: int, n_states: int, n_pairs: int) -> None:
    """Pair p joins the predecessors of state s."""
    head, nxt, prv, _states = _lists(n_states, n_pairs)
    first = w[head + s]
    w[nxt + p] = first
    w[prv + p] = 0
    if first > 0:
        w[prv + first - 1] = p + 1
    w[head + s] = p + 1


@njit(**INLINE)
def _unlink(w: np.ndarray, s: int, p: int, n_states: int, n_pairs: int) -> None:
    """Pair p leaves the predecessors of state s."""
    head, nxt, prv, _states = _lists(n_states, n_pairs)
    after = w[nxt + p]
    before = w[prv + p]
    if before > 0:
        w[nxt + before - 1] = after
    else:
        w[head + s] = after
    if after > 0:
        w[prv + after - 1] = before


@njit(**INLINE)
def _queue_build(w: np.ndarray, bmax: np.ndarray, pq: np.ndarray, m_next: np.ndarray) -> None:
    """The blocks' largest priorities and the predecessor lists, from the priorities and
    the model (``bmax`` all zeros, ``w`` too but its shift: agents.batch.queue_blocks)."""
    n_states = pq.shape[0]
    n_actions = pq.shape[1]
    n_pairs = n_states * n_actions
    shift = w[0]
    states = _lists(n_states, n_pairs)[3]
    for x in range(n_states):
        for y in range(n_actions):
            p = x * n_actions + y
            bmax[p >> shift] = max(bmax[p >> shift], pq[x, y])
            w[states + p] = x
            if m_next[x, y] > 0:
                _link(w, m_next[x, y] - 1, p, n_states, n_pairs)


@njit(**INLINE)
def _queue_pop(w: np.ndarray, bmax: np.ndarray, key: np.ndarray) -> int:
    """The queued pair of the highest priority (the first among equals), taken off the
    queue; -1 when it is empty (every priority of a queued pair is above 0)."""
    shift = w[0]
    best = 0.0
    for b in range(bmax.shape[0]):
        v = bmax[b]
        best = v if v > best else best
    if best == 0.0:
        return -1
    block = 0
    while bmax[block] != best:
        block += 1
    lo = block << shift
    hi = min(lo + (1 << shift), key.shape[0])
    p = lo
    while key[p] != best and p < hi - 1:  # (the block holds it: its largest)
        p += 1
    key[p] = 0.0
    rest = 0.0
    for i in range(lo, hi):
        v = key[i]
        rest = v if v > rest else rest
    bmax[block] = rest
    return p


#: what a kernel's algorithm keeps (its entry in agents.algorithms: two tables, a queue)
#: and its strategy: constants in each compiled copy (see kernel()); and the algorithm's
#: step (a function of agents.steps, compiled with the primitives below)
TWO_TABLES = False
QUEUED = False
KIND = EPSILON_GREEDY
STEP = steps.q_learning

#: one run's arrays and settings: the ``ctx`` a step hands its primitives (rebuilt at
#: each episode, for the schedule's epsilon or temperature)
Run = namedtuple("Run", ["q1", "q2", "updates", "counts", "valid", "n_valid", "regs",
                         "scratch", "both", "rng", "ring_s", "ring_a", "ring_r", "ring_pos",
                         "alpha", "adaptive", "counting", "track", "gamma", "c", "param",
                         "m_next", "m_reward", "m_end", "m_tried", "m_order", "m_regs",
                         "planning", "kappa", "every_action", "e", "lam", "replacing",
                         "e_pairs", "pq", "theta", "pw", "bmax", "flat_next",
                         "flat_reward", "flat_end", "extra"])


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


def prepare(dispatcher: Any, args: tuple[Any, ...]) -> None:
    """Compile ``dispatcher`` for ``args``' types, or load it from the disk cache, at the
    kernels' optimisation level (a call then finds it ready); a compile's time is noted."""
    import time

    signature = tuple(numba.typeof(a) for a in args)
    if signature not in dispatcher.overloads:
        fresh = not _kernel_cache.on_disk(dispatcher)
        started = time.perf_counter()
        with optimised():
            try:
                dispatcher.compile(signature)
            except Exception as exc:  # noqa: BLE001 - a learner's step that numba refuses
                step = getattr(dispatcher, "_tabrl_step", None)
                if step is None:
                    raise
                raise StepCompileError(_where_it_failed(exc, step)) from None
        if fresh:
            _kernel_cache.note_time(dispatcher.py_func.__name__, time.perf_counter() - started)


class StepCompileError(ValueError):
    """A learner's step the engine cannot compile: the message names its file and line."""


def _where_it_failed(exc: BaseException, step: Any) -> str:
    """"PATH:LINE: the engine cannot compile this step: WHY", from numba's error: the
    last place in the step's file it names (where typing or lowering stopped), and what
    stopped it, in a line."""
    import re

    text = re.sub(r"\x1b\[[0-9;]*m", "", str(exc))
    path = step.__code__.co_filename
    name = os.path.basename(path)
    places = [int(n) for f, n in re.findall(r'File "([^"]+)", line (\d+)', text)
              + re.findall(r"at (\S+) \((\d+)\)", text) if os.path.basename(f) == name]
    line = places[-1] if places else step.__code__.co_firstlineno
    found = {key: next((x.strip() for x in text.splitlines() if key in x), "")
             for key in ("Untyped global name", "Unknown attribute", "NRT required",
                         "No implementation of function", "Cannot", "Invalid use")}
    if found["Untyped global name"]:
        why = found["Untyped global name"].split(":")[0] + " (not a primitive, a number or a " \
            "function of this file)"
    elif found["Unknown attribute"]:
        why = found["Unknown attribute"]
    elif found["NRT required"]:
        why = "it makes a new list, dict or array (the engine's loop allocates nothing: " \
              "keep numbers, and the arrays the primitives give)"
    else:
        why = next((v for v in found.values() if v), "") or \
            next((x.strip() for x in text.splitlines() if x.strip()
                  and not x.startswith(("Failed in", "- Resolution"))), type(exc).__name__)
    return f"{path}:{line}: the engine cannot compile this step: {why[:160]}"


def on_disk(algorithm: int, kind: int) -> bool:
    """Whether that pair's kernel is in the disk cache (its first use here loads it)."""
    return _kernel_cache.on_disk(kernel(algorithm, kind))


def compiled(algorithm: int, kind: int) -> bool:
    """Whether that pair's kernel has been compiled or loaded in this process."""
    dispatcher = _KERNELS.get((int(algorithm), int(kind)))
    return dispatcher is not None and bool(dispatcher.signatures)
