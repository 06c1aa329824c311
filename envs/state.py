"""An env's state as plain data: where it is in its episode and its random generator.

For the lab file: the app saves each agent's env mid-episode and resumes it exactly. A
toy_text env (and ours) keeps its state in a few scalar attributes (``s``, ``lastaction``,
Taxi's ``taxi_orientation``), its ``np_random`` generator, and its wrappers' counters
(``TimeLimit``'s elapsed steps). :func:`snapshot` collects exactly those, as JSON-ready
values; :func:`restore` puts them back on an env made the same way.
"""

from __future__ import annotations

from typing import Any

import numpy as np

_SCALARS = (bool, int, float, str, type(None))
_SKIP = {"render_mode", "metadata", "spec"}


def _layers(env: Any) -> list[Any]:
    layers = [env]
    while hasattr(layers[-1], "env") and layers[-1] is not layers[-1].unwrapped:
        layers.append(layers[-1].env)
    if layers[-1] is not env.unwrapped:
        layers.append(env.unwrapped)
    return layers


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    return value


def snapshot(env: Any) -> dict[str, Any]:
    """The env's state: each layer's scalar attributes, and the generator's state."""
    layers = []
    for layer in _layers(env):
        values = {}
        for name, value in vars(layer).items():
            value = _plain(value)
            if name in _SKIP or name.startswith("__") or not isinstance(value, _SCALARS):
                continue
            values[name] = value
        layers.append({"type": type(layer).__name__, "values": values})
    unwrapped = env.unwrapped
    rng = getattr(unwrapped, "_np_random", None)
    generator = None if rng is None else _plain_state(rng.bit_generator.state)
    return {"layers": layers, "np_random": generator,
            "np_random_seed": _plain(getattr(unwrapped, "_np_random_seed", None))}


def _plain_state(state: Any) -> Any:
    if isinstance(state, dict):
        return {k: _plain_state(v) for k, v in state.items()}
    if isinstance(state, np.ndarray):
        return [int(x) for x in state.ravel()]
    return _plain(state)


def restore(env: Any, state: dict[str, Any]) -> None:
    """Put ``state`` (from :func:`snapshot` of an env made the same way) back on ``env``.
    ValueError if it was taken from a differently built env."""
    layers = _layers(env)
    saved = state.get("layers")
    if not isinstance(saved, list) or [s.get("type") for s in saved] != \
            [type(layer).__name__ for layer in layers]:
        raise ValueError("the saved env state is for another env")
    for layer, values in zip(layers, saved, strict=True):
        for name, value in dict(values.get("values", {})).items():
            if not isinstance(value, _SCALARS):
                raise ValueError(f"bad saved env attribute {name!r}")
            setattr(layer, name, value)
    generator = state.get("np_random")
    unwrapped = env.unwrapped
    if generator is not None:
        name = generator.get("bit_generator")
        bit_class = getattr(np.random, str(name), None)
        if not (isinstance(bit_class, type) and issubclass(bit_class, np.random.BitGenerator)):
            raise ValueError(f"unknown bit generator {name!r}")
        bits = bit_class()
        bits.state = generator
        unwrapped._np_random = np.random.Generator(bits)
        unwrapped._np_random_seed = state.get("np_random_seed")
    after = getattr(unwrapped, "after_restore", None)
    if callable(after):  # a map rebuilds its table from the restored grid and wind
        after()
