"""Road excitations: the paper's signals, ISO 8608 random roads and discrete obstacles.

Every road is a pure function of its resolved spec (including its seed) and time, evaluated
inside the compiled kernel at every RK4 stage; see :mod:`qcar_env.roads.spec` for the keys.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .core import ROAD_WIDTH
from .iso8608 import CLASS_GD0, N0, N_HI, N_LO
from .mixture import MixtureSampler, sample_mixture, validate_mixture
from .mixture_program import MixtureProgram
from .spec import KINDS, SCENARIOS, gd0, pack, resolve

__all__ = ["KINDS", "SCENARIOS", "CLASS_GD0", "N0", "N_LO", "N_HI", "ROAD_WIDTH", "resolve", "pack", "gd0",
           "MixtureSampler", "MixtureProgram", "sample_mixture", "validate_mixture", "profile", "plot_psd"]


def profile(spec: str | Mapping[str, Any], duration: float, dt: float = 1e-3,
            rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, r, r') of a road sampled every ``dt`` seconds for ``duration`` seconds, exactly as the
    kernel sees it at sub-step boundaries with ``sim_dt = dt``."""
    from ..kernel import road_profile

    resolved = resolve(spec, rng)
    n = int(round(duration / dt)) + 1
    r, dr = road_profile(pack(resolved), float(dt), n)
    return np.arange(n) * dt, r, dr


def plot_psd(spec: str | Mapping[str, Any], duration: float = 600.0, dt: float = 1e-3, ax=None,
             classes: str = "ABCDEFGH"):
    """Welch PSD of a generated road against the ISO 8608 class lines, in spatial frequency.

    Returns the matplotlib Axes. Uses the spec's speed to convert time to distance.
    """
    from scipy.signal import welch

    resolved = resolve(spec)
    speed = float(resolved.get("speed", 20.0))
    t, r, _ = profile(resolved, duration, dt)
    f, p = welch(r, fs=1.0 / dt, nperseg=min(len(r), 2**16))
    n = f[1:] / speed
    gd = p[1:] * speed
    if ax is None:
        from matplotlib.figure import Figure

        ax = Figure(figsize=(6, 4.5)).add_subplot()
    ax.loglog(n, gd, lw=0.8, label=f"generated ({resolved['kind']})")
    nn = np.geomspace(N_LO, N_HI, 50)
    for c in classes:
        ax.loglog(nn, CLASS_GD0[c] * (nn / N0) ** -2, "k--", lw=0.5)
        ax.text(N_HI, CLASS_GD0[c] * (N_HI / N0) ** -2, c, fontsize=7, va="center")
    ax.set_xlim(N_LO, N_HI)
    ax.set_xlabel("spatial frequency n [cycles/m]")
    ax.set_ylabel("displacement PSD G_d(n) [m^3]")
    ax.legend(loc="lower left")
    ax.grid(True, which="both", lw=0.3)
    return ax
