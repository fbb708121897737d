"""A road mixture's draws in compiled code, for many generators at once.

``MixtureProgram`` turns a ``MixtureSampler`` into ops that ``draw_specs`` runs on packed
PCG64 states (``qcar_env._pcg64``), and into templates that make the resolved specs from the
drawn values, and into row templates that pack the kernel's road rows of those specs straight
from the values (``rows``): the vector env's autoresets draw all their envs' episodes in one
call. The ops follow the sampler's draws one for one, so the specs, keys and generator states
are the Python path's bit for bit, and so are the rows (tests).
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
from numba import njit

from .. import _pcg64
from .core import COMPONENT, ROAD_WIDTH
from .mixture import PLAN_CHOICE, PLAN_CONST, PLAN_UNIFORM, MixtureSampler
from .spec import DEFAULTS, components, pack, resolve

# the ops of a kind's program, one output slot each: a ``uniform`` or ``log_uniform`` value, a
# ``choice`` index, an obstacle base's presence (then its keys' ops, skipped without it), a seed
# that ``resolve`` draws (unconditionally, or if the base is there), the episode's kernel key
_OP_UNIFORM, _OP_LOG_UNIFORM, _OP_CHOICE, _OP_BASE, _OP_SEED, _OP_SEED_IF, _OP_KEY = range(7)
# the sources of a resolved spec's values in a template
_T_CONST, _T_FLOAT, _T_INT, _T_CHOICE, _T_BASE = range(5)
#: the most row templates of one kind (the product of its choices' and base's options); a kind
#: with more, or whose rows do not trace (``_Drawn``), has its rows packed from its specs
_MAX_ROW_TEMPLATES = 1024


def _normalised(kind: str, key: str, value: Any) -> Any:
    """A constant as ``resolve`` stores it (a float, an int seed, a validated name)."""
    defaults = DEFAULTS[kind]
    spec = {"kind": kind, key: value}
    if "seed" in defaults and key != "seed":
        spec["seed"] = 0
    return resolve(spec)[key]


class _Drawn:
    """A drawn value in a traced road row: the row holds ``scale * v[slot]``. ``components``
    (``pack``'s one definition of the row) run on a spec with these in place of its drawn values
    gives the row's templates; a use of them other than one product with a number (``float()``,
    a sum, a second product) raises TypeError, and the kind's rows are then packed from its
    specs."""

    __slots__ = ("slot", "scale")

    def __init__(self, slot: int, scale: float = 1.0) -> None:
        self.slot, self.scale = slot, scale

    def __mul__(self, c: Any) -> "_Drawn":
        if self.scale != 1.0 or isinstance(c, bool) or not isinstance(c, (int, float)):
            raise TypeError("a traced road value takes one product with a number only")
        return _Drawn(self.slot, float(c))

    __rmul__ = __mul__


class _Traced:
    """The drawn values ``v`` of one row template (``_make``): the discrete slots (choices'
    indices, a base's presence) fixed, the others ``_Drawn``."""

    __slots__ = ("fixed",)

    def __init__(self, fixed: dict[int, int]) -> None:
        self.fixed = fixed

    def __getitem__(self, slot: int) -> Any:
        return self.fixed[slot] if slot in self.fixed else _Drawn(slot)


def _discrete(items: tuple) -> list[tuple[int, int]]:
    """(slot, number of values) of a template's discrete sources, the base's nested ones
    included, in order."""
    out = []
    for _, src, arg in items:
        if src == _T_CHOICE:
            out.append((arg[0], len(arg[1])))
        elif src == _T_BASE:
            out.append((arg[0], 2))
            out.extend(_discrete(arg[1]))
    return out


def _row_template(comps: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(constants, slots (-1: a constant), scales) of a traced row (``pack``'s layout)."""
    const, slot, scale = np.zeros(ROAD_WIDTH), np.full(ROAD_WIDTH, -1, dtype=np.int64), np.ones(ROAD_WIDTH)
    if len(comps) * COMPONENT > ROAD_WIDTH or any(len(c) > COMPONENT for c in comps):
        raise TypeError("the row does not fit")
    for i, comp in enumerate(comps):
        for p, x in enumerate(comp):
            q = i * COMPONENT + p
            if isinstance(x, _Drawn):
                slot[q], scale[q] = x.slot, x.scale
            else:
                const[q] = x
    return const, slot, scale


class MixtureProgram:
    """A mixture's draws as arrays for ``draw_specs`` (compiled), and templates that turn the
    drawn values into the resolved specs ``MixtureSampler`` returns. The ops follow the
    sampler's draws one for one: the kind (``rng.random()`` against the weights' cdf), each
    key's value in the entry's order (an obstacle base's presence and keys at its place), then
    the seeds ``resolve`` draws, then the kernel key ``draw_episode`` draws; so the values, and
    the generator states after them, are the Python path's bit for bit (tests). ``rows`` packs
    the specs' kernel road rows from the values through row templates traced from ``pack``."""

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
        self._plans = [_plan(t) for t in self.templates]
        self._trace_rows()

    def _trace_rows(self) -> None:
        """The road row templates of each kind (``rows``): one per combination of its discrete
        values (mixed radix over ``_discrete``'s slots, the last fastest), from ``components``
        run on the spec ``_make`` makes with the other values ``_Drawn``. A kind that does not
        trace has ``row_first`` -1."""
        n_kinds = len(self.templates)
        width = max([len(_discrete(items)) for _, items in self.templates] + [1])
        self.row_first = np.full(n_kinds, -1, dtype=np.int64)
        self.row_disc = np.zeros((n_kinds, width), dtype=np.int64)
        self.row_radix = np.ones((n_kinds, width), dtype=np.int64)
        self.row_n_disc = np.zeros(n_kinds, dtype=np.int64)
        tables: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        for k, template in enumerate(self.templates):
            disc = _discrete(template[1])
            if math.prod(r for _, r in disc) > _MAX_ROW_TEMPLATES:
                continue
            try:
                rows = [_row_template(components(_make(self._plans[k], _Traced(dict(zip([s for s, _ in disc], combo))),
                                                        _traced_int)))
                        for combo in itertools.product(*(range(r) for _, r in disc))]
            except (TypeError, ValueError):
                continue
            self.row_first[k] = len(tables)
            self.row_n_disc[k] = len(disc)
            for d, (slot, radix) in enumerate(disc):
                self.row_disc[k, d], self.row_radix[k, d] = slot, radix
            tables.extend(rows)
        self.row_const = np.array([t[0] for t in tables]).reshape(-1, ROAD_WIDTH)
        self.row_slot = np.array([t[1] for t in tables], dtype=np.int64).reshape(-1, ROAD_WIDTH)
        self.row_scale = np.array([t[2] for t in tables]).reshape(-1, ROAD_WIDTH)

    @staticmethod
    def _value_op(ops: list, kind: str, key: str, plan: tuple) -> tuple:
        """The template source of one key's value (None for a seed that ``resolve`` draws),
        appending its op."""
        if plan[0] == PLAN_CONST:
            if key == "seed" and plan[1] is None:
                return None  # drawn by resolve
            return (_T_CONST, _normalised(kind, key, plan[1]))
        slot = len(ops) + 1
        if plan[0] == PLAN_CHOICE:
            ops.append((_OP_CHOICE, float(len(plan[1])), 0.0))
            return (_T_CHOICE, (slot, tuple(_normalised(kind, key, o) for o in plan[1])))
        ops.append((_OP_UNIFORM if plan[0] == PLAN_UNIFORM else _OP_LOG_UNIFORM, plan[1], plan[2]))
        return (_T_FLOAT, slot)

    @staticmethod
    def _template(ops: list, kind: str, sources: dict, seed_op: int, flag: int) -> list:
        """(key, source, arg) in ``resolve``'s order for ``kind`` (a placeholder for the base);
        the seed's op appended when ``resolve`` draws it (after every key's value: it runs
        after the mixture's draws)."""
        tpl = []
        for key, default in DEFAULTS[kind].items():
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
        plans = self._plans
        return [_make(plans[int(v[0])], v) for v in values.tolist()]

    def rows(self, values: np.ndarray) -> np.ndarray:
        """The kernel's road rows (``pack``) of the specs of ``draw_specs``'s rows of values,
        one per row: from the row templates in compiled code (``pack_rows``), the same values
        bit for bit; a kind without templates through ``pack`` of its specs."""
        rows = np.empty((values.shape[0], ROAD_WIDTH))
        untraced = pack_rows(values, self.row_first, self.row_n_disc, self.row_disc, self.row_radix, self.row_const,
                             self.row_slot, self.row_scale, rows)
        if untraced:
            m = np.flatnonzero(self.row_first[values[:, 0].astype(np.int64)] < 0)
            rows[m] = [pack(s) for s in self.specs(values[m])]
        return rows


def _traced_int(x: Any) -> Any:
    """``int`` of a drawn value in a traced spec: the value itself (a seed's row entry is its
    float, which holds the int exactly)."""
    return x


def _plan(template: tuple) -> tuple:
    """A template (kind, items) made ready for ``_make``: the spec with every key in
    ``resolve``'s order and the constants in place, then the (key, slot) of its drawn floats and
    ints, the (key, slot, options) of its choices, and (flag slot, plan) of its base or None."""
    kind, items = template
    proto: dict[str, Any] = {"kind": kind}
    floats, ints, choices, base = [], [], [], None
    for key, src, arg in items:
        proto[key] = arg if src == _T_CONST else None
        if src == _T_FLOAT:
            floats.append((key, arg))
        elif src == _T_INT:
            ints.append((key, arg))
        elif src == _T_CHOICE:
            choices.append((key, arg[0], arg[1]))
        elif src == _T_BASE:
            base = (arg[0], _plan(("iso8608", arg[1])))
    return proto, tuple(floats), tuple(ints), tuple(choices), base


def _make(plan: tuple, v: Any, to_int: Any = int) -> dict[str, Any]:
    """The resolved spec of a template's plan (``_plan``) and one env's drawn values ``v``."""
    proto, floats, ints, choices, base = plan
    out = proto.copy()
    for key, slot in floats:
        out[key] = v[slot]
    for key, slot in ints:
        out[key] = to_int(v[slot])
    for key, slot, options in choices:
        out[key] = options[int(v[slot])]
    if base is not None:
        if v[base[0]] != 0.0:  # the base, when drawn
            out["base"] = _make(base[1], v, to_int)
        else:
            del out["base"]
    return out


@njit(cache=True)
def pack_rows(values, first, n_disc, disc, radix, const, slot, scale, rows):
    """rows[m] = the road row of values[m] (``MixtureProgram.rows``): the template of its kind
    and discrete values, each entry a constant or ``scale * values[m, slot]``. Returns the
    number of rows whose kind has no templates (left unwritten)."""
    untraced = 0
    for m in range(values.shape[0]):
        k = int(values[m, 0])
        if first[k] < 0:
            untraced += 1
            continue
        t = 0
        for d in range(n_disc[k]):
            t = t * radix[k, d] + int(values[m, disc[k, d]])
        t += first[k]
        for p in range(rows.shape[1]):
            s = slot[t, p]
            rows[m, p] = const[t, p] if s < 0 else scale[t, p] * values[m, s]
    return untraced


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
