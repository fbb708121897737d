"""Identify an MR damper from force records: make test-rig records of a known Bouc-Wen damper
(sine strokes at several voltages, with measurement noise), save and reload them as the CSV a
rig would give, fit the model's free parameters from a start far from the truth
(``qcar_env.identify.fit``) and compare the fitted values with the truth.

The same fit from the command line: ``qcar identify --model bouc_wen --data records.csv``
(docs/identification.md; configs/identify/ has config-file examples).

    python examples/identify_damper.py                      # 5 voltages, 2 strokes, 4 starts -> results/examples/
    python examples/identify_damper.py --quick --out /tmp/ex
"""

from __future__ import annotations

import argparse
from pathlib import Path

from qcar_env import identify as idf
from qcar_env.dampers import BoucWenParams

#: the damper to recover: the paper's Bouc-Wen form at vehicle scale (Table 5's gamma = 1 1/m^2
#: would act as a linear spring on cm strokes, leaving gamma and k0 unidentifiable)
TRUTH = BoucWenParams(gamma=4e4, a=1.0, k0=2000.0, c0a=250.0, c0b=250.0, alpha_a=5000.0, alpha_b=23000.0)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="3 voltages, one stroke, one start")
    parser.add_argument("--noise", type=float, default=0.01, help="force noise / RMS force (default 0.01)")
    parser.add_argument("--out", default="results/examples", help="folder for records.csv and fit.png "
                                                              "(default results/examples)")
    args = parser.parse_args(argv)
    out = Path(args.out)

    voltages = [0.0, 2.5, 5.0] if args.quick else [0.0, 1.25, 2.5, 3.75, 5.0]
    strokes = ([0.01], [2.0]) if args.quick else ([0.01, 0.02], [2.0, 1.0])  # amplitudes [m], frequencies [Hz]
    records = idf.synthesize(TRUTH, voltages, amplitude=strokes[0], frequency=strokes[1], cycles=2, dt=1e-3,
                             noise=args.noise, rng=0)
    csv = idf.save_records(records, out / "records.csv")
    records = idf.load_records(csv)
    print(f"{len(records)} records ({len(strokes[0])} strokes x {len(voltages)} voltages, {args.noise:.0%} noise) "
          f"-> {csv}")

    free = idf.DEFAULT_FREE["bouc_wen"]
    start = {k: getattr(TRUTH, k) * (1.5 if i % 2 == 0 else 0.6) for i, k in enumerate(free)}
    print(f"fitting {', '.join(free)} from a start 0.6-1.5 x the truth ...")
    res = idf.fit(TRUTH, records, x0=start, starts=1 if args.quick else 4, seed=0)
    print(res.report("Bouc-Wen fitted to synthetic records"))

    print(f"{'parameter':<10}{'truth':>12}{'fitted':>12}{'error':>9}")
    for k in free:
        truth, got = getattr(TRUTH, k), res.values[k]
        print(f"{k:<10}{truth:>12.6g}{got:>12.6g}{100 * abs(got - truth) / abs(truth):>8.2f}%")
    print(f"relative rms force error: {res.rel_rms:.4f}")
    idf.plot_fit(res, records, out / "fit.png", title="Bouc-Wen fit to synthetic records")
    print(f"wrote {out / 'fit.png'}")


if __name__ == "__main__":
    main()
