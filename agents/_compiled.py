"""The engine's compiled parts below the steps: how a kernel's functions are compiled
(:func:`jit`), numpy's SFC64 draw, arrays that own nothing (:func:`unowned`), every rule of
:mod:`agents.rules` compiled against the draw (:data:`RULES`), and the engine's own helpers
(an outcome's draw, a model's layer, prioritized sweeping's queue and predecessor lists).

``_kernels.py`` builds each kernel from these and the steps; the kernels' cache digest
covers this file (``agents._kernel_cache.SOURCES``).

Four things make a kernel compile in seconds (one kernel 7 s here, against 52 s before
them; ``benchmarks/bench_compile.py``): every function is compiled once as a function of
its own and marked for LLVM to inline (:data:`INLINE`: numba's own inlining copied each
callee's IR at every call, with its callees', 356 times a kernel), without the wrappers
Python would need to call it; the runs are shared among threads in Python (numba's
``parallel`` compiled the loop twice: once for its parallel region); the choice of
strategy is a branch on a constant the compiler prunes before it types anything; and LLVM
optimises at level 1 (:func:`optimised`: faster to compile than level 3, and here as fast
to run, or faster).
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

from agents import _kernel_cache, rules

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


#: one run's arrays and settings: the ``ctx`` a step hands its primitives (rebuilt at
#: each episode, for the schedule's epsilon or temperature)
Run = namedtuple("Run", ["q1", "q2", "updates", "counts", "valid", "n_valid", "regs",
                         "scratch", "both", "rng", "ring_s", "ring_a", "ring_r", "ring_pos",
                         "alpha", "adaptive", "counting", "track", "gamma", "c", "param",
                         "m_next", "m_reward", "m_end", "m_tried", "m_order", "m_regs",
                         "planning", "kappa", "every_action", "e", "lam", "replacing",
                         "e_pairs", "pq", "theta", "pw", "bmax", "flat_next",
                         "flat_reward", "flat_end", "extra"])


RULES = _compile_rules()
sample_index = RULES["sample_index"]
normal = RULES["normal"]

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
