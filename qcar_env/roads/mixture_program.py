"""A road mixture's draws in compiled code, for many generators at once.

``MixtureProgram`` turns a ``MixtureSampler`` into ops that ``draw_specs`` runs on packed
PCG64 states (``qcar_env._pcg64``), and into templates that make the resolved specs from the
drawn values: the vector env's autoresets draw all their envs' episodes in one call. The ops
follow the sampler's draws one for one, so the specs, keys and generator states are the Python
path's bit for bit (tests).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from .. import _pcg64
from .mixture import _CHOICE, _CONST, _UNIFORM, MixtureSampler
from .spec import _DEFAULTS, resolve

# the ops of a kind's program, one output slot each: a ``uniform`` or ``log_uniform`` value, a
# ``choice`` index, an obstacle base's presence (then its keys' ops, skipped without it), a seed
# that ``resolve`` draws (unconditionally, or if the base is there), the episode's kernel key
_OP_UNIFORM, _OP_LOG_UNIFORM, _OP_CHOICE, _OP_BASE, _OP_SEED, _OP_SEED_IF, _OP_KEY = range(7)
# the sources of a resolved spec's values in a template
_T_CONST, _T_FLOAT, _T_INT, _T_CHOICE, _T_BASE = range(5)


def _normalised(kind: str, key: str, value: Any) -> Any:
    """A constant as ``resolve`` stores it (a float, an int seed, a validated name)."""
    defaults = _DEFAULTS[kind]
    spec = {"kind": kind, key: value}
    if "seed" in defaults and key != "seed":
        spec["seed"] = 0
    return resolve(spec)[key]


class MixtureProgram:
    """A mixture's draws as arrays for ``draw_specs`` (compiled), and templates that turn the
    drawn values into the resolved specs ``MixtureSampler`` returns. The ops follow the
    sampler's draws one for one: the kind (``rng.random()`` against the weights' cdf), each
    key's value in the entry's order (an obstacle base's presence and keys at its place), then
    the seeds ``resolve`` draws, then the kernel key ``draw_episode`` draws; so the values, and
    the generator states after them, are the Python path's bit for bit (tests)."""

    def __init__(self, sampler: MixtureSampler) -> None:
        self.cdf = np.array(sampler.cdf)
        programs, self.templates = [], []
        for kind, keys, base in sampler.plans:
            ops: list[tuple[int, float, float]] = []
            sources: dict[str, tuple] = {}
            base_tpl = None
            for key, plan in keys:
                if plan is None:  # the base: presence, then its keys
                    flag = len(ops)
                    ops.append((_OP_BASE, base[0], 0.0))
                    bsrc: dict[str, tuple] = {}
                    for bkey, bplan in base[1]:
                        if bkey != "kind":
                            bsrc[bkey] = self._value_op(ops, "iso8608", bkey, bplan)
                    ops[flag] = (_OP_BASE, base[0], float(len(ops) - flag - 1))
                    base_tpl = (flag, bsrc)
                else:
                    sources[key] = self._value_op(ops, kind, key, plan)
            tpl = self._template(ops, kind, sources, _OP_SEED, -1)
            sub = None
            if base_tpl is not None:  # resolved at the obstacle's key "base": its seed drawn there
                flag, bsrc = base_tpl
                if "speed" not in bsrc:  # the obstacle's speed (``resolve``)
                    bsrc["speed"] = next((src, arg) for k, src, arg in tpl if k == "speed")
                sub = ("base", _T_BASE, (flag + 1, tuple(self._template(ops, "iso8608", bsrc, _OP_SEED_IF, flag))))
            tpl = [t if t[0] != "base" else sub for t in tpl if t[0] != "base" or sub is not None]
            ops.append((_OP_KEY, 0.0, 0.0))
            programs.append(ops)
            self.templates.append((kind, tuple(tpl)))
        width = max(len(p) for p in programs)
        self.n_slots = width + 1  # slot 0: the kind's index
        self.ops = np.zeros((len(programs), width), dtype=np.int64)
        self.pa = np.zeros((len(programs), width))
        self.pb = np.zeros((len(programs), width))
        self.lens = np.array([len(p) for p in programs], dtype=np.int64)  # also the KEY op's slot
        for k, prog in enumerate(programs):
            for j, (op, a, b) in enumerate(prog):
                self.ops[k, j], self.pa[k, j], self.pb[k, j] = op, a, b

    @staticmethod
    def _value_op(ops: list, kind: str, key: str, plan: tuple) -> tuple:
        """The template source of one key's value (None for a seed that ``resolve`` draws),
        appending its op."""
        if plan[0] == _CONST:
            if key == "seed" and plan[1] is None:
                return None  # drawn by resolve
            return (_T_CONST, _normalised(kind, key, plan[1]))
        slot = len(ops) + 1
        if plan[0] == _CHOICE:
            ops.append((_OP_CHOICE, float(len(plan[1])), 0.0))
            return (_T_CHOICE, (slot, tuple(_normalised(kind, key, o) for o in plan[1])))
        ops.append((_OP_UNIFORM if plan[0] == _UNIFORM else _OP_LOG_UNIFORM, plan[1], plan[2]))
        return (_T_FLOAT, slot)

    @staticmethod
    def _template(ops: list, kind: str, sources: dict, seed_op: int, flag: int) -> list:
        """(key, source, arg) in ``resolve``'s order for ``kind`` (a placeholder for the base);
        the seed's op appended when ``resolve`` draws it (after every key's value: it runs
        after the mixture's draws)."""
        tpl = []
        for key, default in _DEFAULTS[kind].items():
            if key == "base":
                tpl.append(("base", None, None))
            elif sources.get(key) is not None:
                tpl.append((key, *sources[key]))
            elif key == "seed":  # absent, or the constant None: drawn
                ops.append((seed_op, float(flag), 0.0))
                tpl.append((key, _T_INT, len(ops)))
            else:
                tpl.append((key, _T_CONST, _normalised(kind, key, default)))
        return tpl

    def draw(self, S: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One episode's draws for each generator in rows ``idx`` of the packed states ``S``
        (``_pcg64``; advanced): the values (``specs``) and the episodes' kernel keys."""
        out = np.empty((idx.size, self.n_slots))
        draw_specs(S, idx, self.cdf, self.ops, self.pa, self.pb, self.lens, out)
        return out, out[np.arange(idx.size), self.lens[out[:, 0].astype(np.int64)]]

    def specs(self, values: np.ndarray) -> list[dict[str, Any]]:
        """The resolved specs of ``draw_specs``'s rows of values."""
        tpls = self.templates
        return [_build(tpls[int(v[0])], v) for v in values.tolist()]


def _build(template: tuple, v: list) -> dict[str, Any]:
    """The resolved spec of a template (kind, items) and one env's drawn values ``v``."""
    kind, items = template
    out: dict[str, Any] = {"kind": kind}
    for key, src, arg in items:
        if src == _T_FLOAT:
            out[key] = v[arg]
        elif src == _T_CONST:
            out[key] = arg
        elif src == _T_CHOICE:
            out[key] = arg[1][int(v[arg[0]])]
        elif src == _T_INT:
            out[key] = int(v[arg])
        elif v[arg[0]] != 0.0:  # the base, when drawn
            out[key] = _build(("iso8608", arg[1]), v)
    return out


@njit(cache=True)
def draw_specs(S, idx, cdf, ops, pa, pb, lens, out):
    """Run the program (``MixtureProgram``) for the generators in rows idx of the packed states
    S (``_pcg64``): out[m, 0] the kind's index, out[m, 1 + j] op j's value. Advances those rows
    as the Python draws advance the generators."""
    n_kinds = cdf.size
    for m in range(idx.size):
        i = idx[m]
        for j in range(out.shape[1]):
            out[m, j] = 0.0
        u = _pcg64.random(S, i)
        k = 0
        while k < n_kinds - 1 and cdf[k] <= u:  # bisect_right(cdf, u)
            k += 1
        out[m, 0] = k
        j = 0
        while j < lens[k]:
            op = ops[k, j]
            if op == _OP_UNIFORM:
                out[m, j + 1] = pa[k, j] + pb[k, j] * _pcg64.random(S, i)
            elif op == _OP_LOG_UNIFORM:
                out[m, j + 1] = math.exp(pa[k, j] + pb[k, j] * _pcg64.random(S, i))
            elif op == _OP_CHOICE:
                out[m, j + 1] = _pcg64.integers(S, i, int(pa[k, j]))
            elif op == _OP_BASE:
                present = _pcg64.random(S, i) < pa[k, j]
                out[m, j + 1] = 1.0 if present else 0.0
                if not present:
                    j += int(pb[k, j])
            elif op == _OP_SEED or op == _OP_KEY or (op == _OP_SEED_IF and out[m, int(pa[k, j]) + 1] != 0.0):
                out[m, j + 1] = _pcg64.draw_key(S, i)
            j += 1
