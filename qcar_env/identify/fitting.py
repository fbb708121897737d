"""The least-squares fit (:func:`fit`) and its parameter spaces: default free sets and bounds per
model, tied and fixed parameters, log scaling."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ..dampers import DAMPERS, make_damper, response
from .records import MIN_SAMPLES, Record, as_records
from .result import FitResult
from .targets import DamperLike

#: identifiable default free parameters per model (the rest keep the start's values): Bouc-Wen
#: keeps n = 2, beta = 0, A (A, gamma and alpha only act as A/gamma-scaled products: one must be
#: fixed) and f0; Spencer likewise keeps A, and n = 2, beta = gamma by its class; LuGre keeps sigma0
#: (f_c, f_s and sigma0 enter only as f_c/sigma0 and f_s/sigma0) and the terms that carry < 1 % of
#: the force at its Table 4 values (sigma_a, sigma_b, sigma2_a, sigma2_b); Spencer keeps the
#: accumulator stiffness k1 and the field gain of c1 (c1b), each under 1 % of its Table 1 force;
#: Bingham keeps its smoothing velocity v_eps.
DEFAULT_FREE: dict[str, tuple[str, ...]] = {
    "bingham": ("c0", "f0", "fc_a", "fc_b"),
    "dahl": ("k", "k_wa", "k_wb", "rho"),
    "lugre": ("f_c", "f_s", "v_s", "sigma1"),
    "bouc_wen": ("gamma", "k0", "c0a", "c0b", "alpha_a", "alpha_b"),
    "spencer": ("alpha_a", "alpha_b", "c0a", "c0b", "k0", "c1a", "gamma"),
    "variable": ("c_min", "c_max"),
}

#: default bounds (physical ranges, SI units) per model and parameter; a parameter whose lower
#: bound is > 0 is fitted in ln p
DEFAULT_BOUNDS: dict[str, dict[str, tuple[float, float]]] = {
    "bingham": {"c0": (1.0, 1e5), "f0": (-1e4, 1e4), "fc_a": (1e-2, 1e5), "fc_b": (1e-3, 1e5),
                "v_eps": (1e-4, 1.0)},
    "dahl": {"k": (1.0, 1e5), "k_wa": (1e-1, 1e5), "k_wb": (1e-2, 1e5), "rho": (1e-1, 1e4)},
    "lugre": {"f_c": (1e-2, 1e5), "f_s": (1e-2, 1e5), "v_s": (1e-4, 10.0), "sigma0": (1.0, 1e8),
              "sigma_a": (1e-2, 1e8), "sigma_b": (1e-3, 1e8), "sigma1": (1.0, 1e7), "sigma2_a": (1e-4, 1e5),
              "sigma2_b": (1e-5, 1e5)},
    "bouc_wen": {"gamma": (1e-2, 1e8), "beta": (-1e7, 1e7), "a": (1e-3, 1e3), "n": (1.0, 4.0),
                 "k0": (-1e5, 1e6), "c0a": (1.0, 1e5), "c0b": (1e-2, 1e5), "alpha_a": (1.0, 1e8),
                 "alpha_b": (1e-1, 1e8), "f0": (-1e4, 1e4)},
    "spencer": {"alpha_a": (1.0, 1e7), "alpha_b": (1e-1, 1e7), "c0a": (1.0, 1e6), "c0b": (1e-2, 1e6),
                "k0": (1.0, 1e6), "c1a": (1.0, 1e7), "c1b": (1e-2, 1e7), "k1": (1e-1, 1e6),
                "gamma": (1e2, 1e9), "a": (1e-1, 1e4)},
    "variable": {"c_min": (1e-1, 1e5), "c_max": (1.0, 1e6)},
}

#: model -> {parameter: the parameter it follows} (set equal to it, never fitted itself)
TIED: dict[str, dict[str, str]] = {"spencer": {"beta": "gamma"}}
#: model -> {parameter: why it cannot be fitted}
FIXED: dict[str, dict[str, str]] = {"spencer": {"n": "SpencerParams needs n = 2 (its exact z update)"}}


# --------------------------------------------------------------------------- parameters

def _model_name(params: Any) -> str:
    return str(type(params).name)


@dataclass(frozen=True)
class _Space:
    """The free parameters and their scaling."""

    names: tuple[str, ...]
    lo: np.ndarray
    hi: np.ndarray
    log: np.ndarray

    def to_theta(self, p: np.ndarray) -> np.ndarray:
        return np.where(self.log, np.log(np.where(self.log, p, 1.0)), p)

    def to_p(self, theta: np.ndarray) -> np.ndarray:
        return np.where(self.log, np.exp(np.where(self.log, theta, 0.0)), theta)

    @property
    def theta_lo(self) -> np.ndarray:
        return self.to_theta(self.lo)

    @property
    def theta_hi(self) -> np.ndarray:
        return self.to_theta(self.hi)


def _valid_free(model: str, params: Any) -> list[str]:
    skip = set(TIED.get(model, {})) | set(FIXED.get(model, {}))
    return [f.name for f in fields(params) if f.name not in skip]


def _check_name(model: str, params: Any, name: str, what: str) -> None:
    valid = _valid_free(model, params)
    if name in valid:
        return
    if name in TIED.get(model, {}):
        raise ValueError(f"{what} {name!r} of model {model!r} is tied to {TIED[model][name]!r} (the model's class "
                         f"needs them equal); free {TIED[model][name]!r} instead; valid: {valid}")
    if name in FIXED.get(model, {}):
        raise ValueError(f"{what} {name!r} of model {model!r} is fixed: {FIXED[model][name]}; valid: {valid}")
    raise ValueError(f"unknown {what} {name!r} for model {model!r}; valid: {valid}")


def _with(params: Any, values: Mapping[str, float]) -> Any:
    """``params`` with ``values`` set and its tied parameters following (ValueError if invalid)."""
    model = _model_name(params)
    vals = {k: float(v) for k, v in values.items()}
    for dep, src in TIED.get(model, {}).items():
        if src in vals:
            vals[dep] = vals[src]
    return replace(params, **vals)


def _space(model: str, params: Any, free: Sequence[str],
           bounds: Mapping[str, Sequence[float]] | None) -> _Space:
    table = DEFAULT_BOUNDS.get(model, {})
    user = dict(bounds or {})
    for k in user:
        if k not in [f.name for f in fields(params)]:
            _check_name(model, params, k, "bounds parameter")
    lo, hi = [], []
    for name in free:
        if name in user:
            b = tuple(float(v) for v in user[name])
            if len(b) != 2:
                raise ValueError(f"bounds of {name!r} must be (low, high), got {user[name]!r}")
        elif name in table:
            b = table[name]
        else:  # a model without a table: three decades either side of the start
            p0 = float(getattr(params, name))
            b = (p0 * 1e-3, p0 * 1e3) if p0 > 0 else (-1e6, 1e6)
        if not (math.isfinite(b[0]) and math.isfinite(b[1]) and b[0] < b[1]):
            raise ValueError(f"bounds of {name!r} must be finite with low < high, got {b}")
        lo.append(b[0])
        hi.append(b[1])
    lo_a, hi_a = np.array(lo), np.array(hi)
    return _Space(tuple(free), lo_a, hi_a, lo_a > 0)


# --------------------------------------------------------------------------- fit

def _resolve_free(model: str, params: Any, free: Sequence[str] | str | None) -> tuple[str, ...]:
    if free is None:
        names = DEFAULT_FREE.get(model) or tuple(_valid_free(model, params))
    else:
        names = tuple(s.strip() for s in (free.split(",") if isinstance(free, str) else free) if s.strip())
    if not names:
        raise ValueError(f"no free parameters given; valid: {_valid_free(model, params)}")
    seen = set()
    for k in names:
        _check_name(model, params, k, "parameter")
        if k in seen:
            raise ValueError(f"parameter {k!r} is listed twice in free")
        seen.add(k)
    return names


def fit(model_or_params: DamperLike, records: Record | Iterable[Record], free: Sequence[str] | str | None = None,
        bounds: Mapping[str, Sequence[float]] | None = None, starts: int = 4, seed: int | None = 0,
        x0: Mapping[str, float] | None = None, *, spread: float | None = 10.0, weights: str = "relative",
        discard: float = 0.0, substeps: int = 10, max_nfev: int | None = None, tol: float = 1e-10,
        diff_step: float | None = None) -> FitResult:
    """Fit the free parameters of a damper model to force records.

    Args:
        model_or_params: a model name (its class defaults are the start), a preset name, a params
            object or a mapping (``{"model": "bouc_wen", "gamma": 4e4}``); the non-free parameters keep
            these values.
        records: one or several :class:`Record`.
        free: parameter names (a sequence or "a,b,c"); default :data:`DEFAULT_FREE`.
        bounds: {name: (low, high)} overriding :data:`DEFAULT_BOUNDS`.
        starts: number of starts: the start itself, then seeded random ones.
        seed: seed of the random starts. x0: start values of free parameters, overriding the params.
        spread: random starts lie within a factor ``spread`` of the start (log-scaled parameters) or
            within ±(spread - 1) × max(|start|, 1e-3 × bound width) (others), inside the bounds;
            None: anywhere in the bounds.
        weights: "relative" (residuals / record RMS force) or "absolute" (N).
        discard: seconds at the start of each record left out of the residuals (the model still runs
            through them from zero internal state).
        substeps: RK4 sub-steps per sample in :func:`qcar_env.dampers.response`.
        max_nfev: evaluations per start (default 100 × free parameters). tol: ftol = xtol = gtol.
        diff_step: relative finite-difference step of the Jacobian (scipy's default when None).
    """
    from scipy.optimize import least_squares
    from scipy.stats import t as student_t

    base = make_damper(model_or_params)
    model = _model_name(base)
    if model == "passive":
        raise ValueError("the passive damper has no parameters to fit; valid models: "
                         f"{[m for m in DAMPERS if m != 'passive']}")
    recs = as_records(records)
    names = _resolve_free(model, base, free)
    if x0:
        for k in x0:
            if k not in names:
                _check_name(model, base, k, "x0 parameter")
                raise ValueError(f"x0 parameter {k!r} is not free; free: {list(names)}")
        try:
            base = _with(base, x0)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"x0 is not a valid {model} parameter set: {exc}") from None
    space = _space(model, base, names, bounds)
    p_start = np.array([float(getattr(base, k)) for k in names])
    for k, v, lo, hi in zip(names, p_start, space.lo, space.hi):
        if not lo <= v <= hi:
            raise ValueError(f"start value {k} = {v:g} is outside its bounds ({lo:g}, {hi:g})")
    if weights not in ("relative", "absolute"):
        raise ValueError(f"weights must be 'relative' or 'absolute', got {weights!r}")
    if int(starts) < 1:
        raise ValueError(f"starts must be >= 1, got {starts!r}")
    if spread is not None and not spread > 1:
        raise ValueError(f"spread must be > 1 or None, got {spread!r}")

    masks = []
    for r in recs:
        m = (r.t - r.t[0]) >= discard - 1e-12 * max(1.0, abs(discard))
        if m.sum() < MIN_SAMPLES:
            raise ValueError(f"record {r.name}: discard = {discard:g} s leaves {int(m.sum())} samples "
                             f"(at least {MIN_SAMPLES} are needed)")
        masks.append(m)
    w = [max(float(np.sqrt(np.mean(r.force[m] ** 2))), 1e-12) if weights == "relative" else 1.0
         for r, m in zip(recs, masks)]
    data = np.concatenate([r.force[m] / wi for r, m, wi in zip(recs, masks, w)])
    m_total = data.size
    penalty = 1e3 * max(1.0, float(np.sqrt(np.mean(data ** 2))))

    def forces(params: Any) -> list[np.ndarray]:
        return [response(params, r.displacement, r.voltage, r.dt, substeps) for r in recs]

    def params_of(theta: np.ndarray) -> Any:
        return _with(base, dict(zip(names, space.to_p(theta).tolist())))

    def residuals(theta: np.ndarray) -> np.ndarray:
        try:
            fs = forces(params_of(theta))
        except ValueError:  # outside the class's valid set (__post_init__)
            return np.full(m_total, penalty)
        res = np.concatenate([f[m] / wi for f, m, wi in zip(fs, masks, w)]) - data
        if not np.isfinite(res).all():  # a diverging integration
            return np.full(m_total, penalty)
        return res

    rng = np.random.default_rng(seed)
    th_lo, th_hi = space.theta_lo, space.theta_hi
    th0 = space.to_theta(p_start)
    if spread is None:
        r_lo, r_hi = th_lo, th_hi
    else:
        width = np.where(space.log, math.log(spread),
                         (spread - 1.0) * np.maximum(np.abs(p_start), 1e-3 * (space.hi - space.lo)))
        r_lo, r_hi = np.maximum(th_lo, th0 - width), np.minimum(th_hi, th0 + width)
    n_free = len(names)
    results = []
    for k in range(int(starts)):
        th = th0.copy() if k == 0 else None
        if th is None:
            for _ in range(100):  # a start the model's class accepts
                cand = rng.uniform(r_lo, r_hi)
                try:
                    params_of(cand)
                except ValueError:
                    continue
                th = cand
                break
        entry: dict[str, Any] = {"start": k, "x0": None, "status": None, "success": False, "message": "",
                                 "cost": math.inf, "nfev": 0, "rel_rms": math.inf}
        if th is None:
            entry.update(status="invalid", message="no valid random start found")
            results.append((entry, None))
            continue
        entry["x0"] = dict(zip(names, space.to_p(th).tolist()))
        th = np.clip(th, th_lo, th_hi)
        r0 = residuals(th)
        if np.all(r0 == penalty):
            entry.update(status="invalid", message="the model diverges or is invalid at this start")
            results.append((entry, None))
            continue
        kw: dict[str, Any] = {}
        if diff_step is not None:
            kw["diff_step"] = diff_step
        sol = least_squares(residuals, th, bounds=(th_lo, th_hi), x_scale="jac", method="trf", ftol=tol, xtol=tol,
                            gtol=tol, max_nfev=max_nfev or 100 * n_free, **kw)
        entry.update(status=int(sol.status), success=bool(sol.status > 0), message=str(sol.message),
                     cost=float(sol.cost), nfev=int(sol.nfev), rel_rms=float(np.sqrt(2.0 * sol.cost / m_total)))
        results.append((entry, sol))

    valid = [(e, s) for e, s in results if s is not None]
    if not valid:
        raise ValueError("no start could be evaluated: the model diverges or is invalid at every start; "
                         "give x0 or narrower bounds")
    best_entry, sol = min(valid, key=lambda es: es[0]["cost"])
    best = int(best_entry["start"])
    theta = sol.x
    fitted = params_of(theta)
    p_fit = space.to_p(theta)

    # covariance from the Jacobian at the optimum
    jac = np.asarray(sol.jac, dtype=float)
    dof = max(m_total - n_free, 1)
    s2 = 2.0 * float(sol.cost) / dof
    active = np.asarray(sol.active_mask) != 0
    stderr: dict[str, float | None] = {}
    ci95: dict[str, tuple[float, float] | None] = {}
    corr: list[list[float | None]] = [[None] * n_free for _ in range(n_free)]
    # column-equilibrated SVD: a direction the data do not see (singular value < 1e-6 of the largest)
    # makes the parameters that take part in it (> 1 % of it) not identifiable
    norms = np.linalg.norm(jac, axis=0)
    seen = norms > 0
    cov = np.full((n_free, n_free), np.inf)
    unident = ~seen
    if seen.any():
        js = jac[:, seen] / norms[seen]
        _, sv, vt = np.linalg.svd(js, full_matrices=False)
        good = sv > sv[0] * 1e-6
        null = vt[~good]
        if null.size:
            unident[np.flatnonzero(seen)[np.any(np.abs(null) > 1e-2, axis=0)]] = True
        cs = (vt[good].T / sv[good] ** 2) @ vt[good] * s2
        cs = cs / np.outer(norms[seen], norms[seen])
        idx = np.flatnonzero(seen)
        cov[np.ix_(idx, idx)] = cs
    q = float(student_t.ppf(0.975, dof))
    for i, k in enumerate(names):
        if unident[i] or active[i] or not np.isfinite(cov[i, i]):
            stderr[k], ci95[k] = None, None
            continue
        se_th = math.sqrt(max(cov[i, i], 0.0))
        if space.log[i]:
            stderr[k] = float(p_fit[i] * se_th)
            with np.errstate(over="ignore"):
                ci95[k] = (float(np.exp(theta[i] - q * se_th)), float(np.exp(theta[i] + q * se_th)))
        else:
            stderr[k] = float(se_th)
            ci95[k] = (float(theta[i] - q * se_th), float(theta[i] + q * se_th))
    for i in range(n_free):
        for j in range(n_free):
            if stderr[names[i]] is not None and stderr[names[j]] is not None and cov[i, i] > 0 and cov[j, j] > 0:
                corr[i][j] = float(cov[i, j] / math.sqrt(cov[i, i] * cov[j, j]))

    fs = forces(fitted)
    rec_rows, by_v = [], {}
    sum_sq = 0.0
    for r, f, m, wi in zip(recs, fs, masks, w):
        e = f[m] - r.force[m]
        rms_f = float(np.sqrt(np.mean(r.force[m] ** 2)))
        rms_e = float(np.sqrt(np.mean(e ** 2)))
        rel = rms_e / rms_f if rms_f > 0 else math.inf
        rec_rows.append({"name": r.name, "voltage": r.level, "samples": int(m.sum()), "rms_force": rms_f,
                         "rms_error": rms_e, "rel_rms": rel})
        sum_sq += float(np.sum((e / max(rms_f, 1e-12)) ** 2))
        key = r.level
        if key is not None:
            agg = by_v.setdefault(key, [0, 0.0, 0.0, 0])
            agg[0] += 1
            agg[1] += float(np.sum(r.force[m] ** 2))
            agg[2] += float(np.sum(e ** 2))
            agg[3] += int(m.sum())
    volt_rows = []
    for u in sorted(by_v):
        n_r, ff, ee, nn = by_v[u]
        volt_rows.append({"voltage": u, "records": n_r, "rms_force": math.sqrt(ff / nn),
                          "rms_error": math.sqrt(ee / nn), "rel_rms": math.sqrt(ee / ff) if ff > 0 else math.inf})
    return FitResult(
        model=model, params=fitted, start=base, free=names,
        values={k: float(v) for k, v in zip(names, p_fit)}, stderr=stderr, ci95=ci95,
        at_bound=tuple(k for k, a in zip(names, active) if a), records=rec_rows, voltages=volt_rows,
        rel_rms=math.sqrt(sum_sq / m_total), starts=[e for e, _ in results], best=best, correlation=corr,
        weights=weights, discard=float(discard), substeps=int(substeps), dof=int(dof),
        residual_std=math.sqrt(s2), bounds={k: (float(a), float(b)) for k, a, b in zip(names, space.lo, space.hi)},
        forces=fs)
