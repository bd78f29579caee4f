"""Windows centred on the lock-in orbit against windows around j and the full basis (docs/
model.md Sec. 13): the shipped Aster 570 envelope's job of mode j, its omega_s range
narrowed to +-0.15 % around the lock-in coincidence, traced in each basis; the largest
stable antinode amplitude y_max (mm), its frequency, the damper attachment error, CPU time.

    nice .venv/bin/python bench/orbit_window.py --mode 82 --windows 1 3 5 9 --full 120

Bases: each --windows w around j; the orbit-centred window of --orbit w (default 3); the full
basis 1..N for each --full N (with the study's residual modes, referred to the lock-in mode).
Writes bench/results/orbit_window.json (--out).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]


def peak(families, r_mm: float) -> tuple[float, float]:
    """(largest stable y_max [mm], its omega) over the traced branches."""
    best = (float("nan"), float("nan"))
    for b in families:
        for p in b.points:
            if p.floquet is not None and p.floquet.stable:
                y = p.observables.displacement_max * r_mm
                if not best[0] >= y:
                    best = (y, p.observables.omega)
    return best


def main() -> None:
    from conductor_cli.engine.families import compute_families
    from conductor_cli.engine.lock_in import lock_in_coincidence
    from conductor_cli.model.lock_in_modes import mode_window
    from conductor_cli.study.envelope import envelope_study
    from conductor_cli.study.schema import load_study

    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default=str(ROOT / "configs" / "aster570_350m_envelope.yaml"))
    ap.add_argument("--mode", type=int, default=82)
    ap.add_argument("--windows", type=int, nargs="*", default=[1, 3, 5, 9])
    ap.add_argument("--orbit", type=int, default=3)
    ap.add_argument("--full", type=int, nargs="*", default=[])
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "orbit_window.json"))
    args = ap.parse_args()
    study = load_study(args.config)
    study = replace(study, envelope=replace(study.envelope, mode_window=args.orbit))
    mode_study, modes = envelope_study(study)
    case = mode_study.case([m.j for m in modes].index(args.mode))
    j = args.mode
    star = lock_in_coincidence(case.params.with_values(beam_modes=[j]))
    case = replace(case, omega_s_range=(0.9985 * star, 1.0015 * star))
    r_mm = 1e3 * study.engineering["r"]
    bases = [(f"{w} around j", replace(case, params=case.params.with_values(
        beam_modes=mode_window(j, w)), orbit_window=False)) for w in args.windows]
    bases.append((f"{args.orbit} around the orbit", case))
    bases += [(f"1..{n}", replace(case, params=case.params.with_values(beam_modes=n),
                                  orbit_window=False)) for n in args.full]
    rows = []
    for label, c in bases:
        t0 = time.process_time()
        fam = compute_families(c)
        y, omega = peak(fam, r_mm)
        row = {"basis": label, "modes": list(fam.params.mode_numbers)
               if len(fam.params.mode_numbers) < 20 else len(fam.params.mode_numbers),
               "y_max_mm": y, "hz": omega / (2 * 3.141592653589793 * c.params.time_scale),
               "attachment_error": fam.basis.get("damper_attachment_error"),
               "status": str(fam.status), "cpu_s": time.process_time() - t0}
        rows.append(row)
        print(f"{label:>22}: y_max {y:.4f} mm at {row['hz']:.5f} Hz, attachment error "
              f"{row['attachment_error']:.3g}, {row['cpu_s']:.1f} s CPU", flush=True)
    Path(args.out).write_text(json.dumps({
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "mode": j,
        "omega_s_range": list(case.omega_s_range), "rows": rows,
        "load_average": os.getloadavg()}, indent=1) + "\n")


if __name__ == "__main__":
    main()
