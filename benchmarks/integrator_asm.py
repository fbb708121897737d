"""What bounds the kernel's RK4 loop: its SIMD loop body in machine code, counted, and (where
LLVM's ``llvm-mca`` is on PATH) the throughput it models for this CPU.

    python benchmarks/integrator_asm.py                 # Bouc-Wen n = 2 (the default env)
    python benchmarks/integrator_asm.py --damper passive
    python benchmarks/integrator_asm.py --full          # the full loop (energies, end stops, ...)
    python benchmarks/integrator_asm.py --per-env       # per-env parameters (randomised batches)

The integrator of the damper specialisation is compiled again without the disk cache (numba
shows no machine code for cached functions); its vector loop is the basic block with the most
vector-register instructions. Memory operands on ``%rsp`` are register spills and reloads:
AVX2 has 16 vector registers, and an RK4 sub-step holds the state, the stage values and the
per-env parameters of 4 envs per register.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import tempfile

import numpy as np
from numba import njit

from qcar_env import kernel as K
from qcar_env.kernel.integrator import integrate as integrate_loop
from qcar_env.kernel.wk import wk_coefficients
from qcar_env.dampers.registry import CODES, SPECIALISED

#: damper -> kernel variant (Bouc-Wen with n = 2 as the default env runs it, and with the power)
_MODELS = {**CODES, "bouc_wen": SPECIALISED + CODES["bouc_wen"], "bouc_wen_power": CODES["bouc_wen"]}


def loop_body(damper: str, lean: bool = True, uniform: bool = True) -> list[str]:
    """The instructions of the integrator's vector loop for ``damper`` (a key of _MODELS), lean
    (the default env's) or full, with uniform (the default env's) or per-env parameters
    (``kernel.integrator.integrate``)."""
    variant = _MODELS[damper]

    @njit(error_model="numpy")  # as the kernel's integrators, without the cache
    def integrate(X, RB, nb, j0, j1, n_sub, h, C):
        integrate_loop(X, RB, nb, j0, j1, n_sub, h, variant, lean, uniform, False, wk_coefficients(C))

    n_sub = 10
    integrate(np.zeros(K.N_X * K.ROW), np.zeros(K.RB_ROWS * n_sub * K.ROW), K.BLOCK, 0, n_sub, n_sub, 1e-3,
              np.zeros(K.C_WIDTH))
    blocks: list[list[str]] = [[]]
    for line in integrate.inspect_asm(integrate.signatures[0]).splitlines():
        s = line.strip()
        if re.match(r"^\.?[\w$.]+:", s):
            blocks.append([])
        elif s and not s.startswith((".", "#")):
            blocks[-1].append(s)
    return max(blocks, key=lambda b: sum("ymm" in i or "zmm" in i for i in b))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--damper", default="bouc_wen", choices=list(_MODELS))
    ap.add_argument("--mcpu", default="native", help="CPU for llvm-mca (default: this one)")
    ap.add_argument("--full", action="store_true", help="the full loop instead of the lean one")
    ap.add_argument("--per-env", action="store_true",
                    help="per-env parameters (a batch with vehicle or damper randomisation) instead of uniform ones")
    args = ap.parse_args()
    body = loop_body(args.damper, not args.full, not args.per_env)
    mem = [i for i in body if "(%" in i]
    spills = [i for i in mem if "(%rsp)" in i]
    width = 8 if any("zmm" in i for i in body) else 4
    form = f"{'full' if args.full else 'lean'}, {'per-env' if args.per_env else 'uniform'} parameters"
    print(f"{args.damper} ({form}): vector loop of {len(body)} instructions per {width} envs and sub-step; "
          f"{len(mem)} memory operations, {len(spills)} of them on the stack (spills and reloads); "
          f"{sum(i.startswith('vmulpd') for i in body)} multiplies, "
          f"{sum(i.startswith(('vaddpd', 'vsubpd')) for i in body)} adds and subtractions")
    mca = shutil.which("llvm-mca")
    if mca is None:
        print("(llvm-mca not on PATH: no throughput model)")
        return
    with tempfile.NamedTemporaryFile("w", suffix=".s") as fh:
        fh.write("\n".join(body) + "\n")
        fh.flush()
        out = subprocess.run([mca, f"-mcpu={args.mcpu}", "-iterations=100", "-bottleneck-analysis", fh.name],
                             capture_output=True, text=True).stdout
    cycles = re.search(r"Total Cycles:\s+(\d+)", out)
    rthr = re.search(r"Block RThroughput:\s+([\d.]+)", out)
    print(f"llvm-mca ({args.mcpu}): {int(cycles.group(1)) / 100:.1f} cycles per iteration, "
          f"resource bound {rthr.group(1)}")
    busy = sorted(((float(p), name) for name, p in re.findall(r"- (\w+)\s+\[\s*([\d.]+)%\s*\]", out)), reverse=True)
    if busy:
        print("cycles with the resource under pressure:", ", ".join(f"{name} {p:.0f} %" for p, name in busy[:4]))


if __name__ == "__main__":
    main()
