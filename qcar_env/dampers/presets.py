"""Named damper parameter sets beyond the models' defaults (the published tables).

``auto_mr``: a vehicle-scale MR damper for the passenger-car corner (preset ``passenger``) in
the paper's Bouc-Wen form (eqs. (9)-(11), n = 2, β = 0), its parameters identified from a
documented target characteristic (docs/identification.md, ``configs/identify/auto_mr.yaml``).
"""

from __future__ import annotations

from .bouc_wen import BoucWenParams

#: preset name -> parameters; ``make_damper`` accepts these names as it does the model names
DAMPER_PRESETS: dict[str, object] = {
    # fitted by `qcar identify --config configs/identify/auto_mr.yaml` (c0a, c0b, alpha_a, alpha_b,
    # rounded to 4 significant digits; gamma, beta, a, n, k0, f0 fixed there)
    "auto_mr": BoucWenParams(gamma=40000.0, beta=0.0, a=1.0, n=2.0, k0=0.0, c0a=319.1, c0b=451.2,
                             alpha_a=1762.0, alpha_b=9898.0, f0=0.0),
}
