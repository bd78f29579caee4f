"""The nonlinear lock-in orbit against the EBM for the shipped Aster 570 studies (issue 12;
the table of docs/engineering.md Sec. 7): at the study's wind speed and at nu = 1.

    nice .venv/bin/python bench/ebm_consistency.py [CONFIG.yaml ...]

Runs ``conductor sweep`` on each study (default: configs/aster570_350m{,_2ms,_damper,
_damper_2ms}.yaml) into a temporary directory and prints, per study, the largest stable
lock-in orbit at ``wind.speed`` (interpolated in wind speed along the branch table), its tuning
nu = omega_s/omega, the EBM y_max there, and the stable orbit at nu = 1
(:func:`conductor_cli.study.ebm_compare.tuned_orbits`) against the EBM at its frequency; the
EBM with both attachments (``ebm.attachment``: free_wave, the usual one, and compliant).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from conductor_cli.study.ebm_compare import ebm_at_frequency, tuned_orbits
from conductor_cli.study.ebm_report import run_ebm
from conductor_cli.study.schema import load_study

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = [ROOT / "configs" / f"aster570_350m{s}.yaml"
           for s in ("", "_2ms", "_damper", "_damper_2ms")]


def at_speed(data: pd.DataFrame, speed: float):
    """(y [mm], nu) of the largest stable orbit at ``speed``, interpolated between stable rows."""
    best = None
    for _, rows in data.groupby("branch"):
        v = rows["wind_speed"].to_numpy()
        ok = rows["stable"].to_numpy(dtype=bool)
        y = rows["amplitude_mm"].to_numpy()
        nu = (rows["omega_s"] / rows["omega"]).to_numpy()
        for i in range(len(v) - 1):
            brackets = (v[i] - speed) * (v[i + 1] - speed) <= 0 and v[i] != v[i + 1]
            if ok[i] and ok[i + 1] and brackets:
                t = (speed - v[i]) / (v[i + 1] - v[i])
                cand = (y[i] + t * (y[i + 1] - y[i]), nu[i] + t * (nu[i + 1] - nu[i]))
                best = cand if best is None or cand[0] > best[0] else best
    return best or (np.nan, np.nan)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("configs", nargs="*", type=Path, default=DEFAULT)
    args = ap.parse_args()
    exe = Path(sys.executable).with_name("conductor")
    with tempfile.TemporaryDirectory() as tmp:
        for config in args.configs:
            out = Path(tmp) / config.stem
            subprocess.run([str(exe), "sweep", str(config), "--out", str(out), "--force",
                            "--quiet"], check=True, capture_output=True)
            study = load_study(config)
            data = pd.read_csv(out / "branches.csv")
            data = data[data["family"] == "lock-in"]
            speed = study.physical.wind.speed
            y, nu = at_speed(data, speed)
            line = f"{config.stem}: V = {speed:g} m/s: nonlinear {y:.2f} mm (nu = {nu:.4f})"
            r = study.physical.conductor.r
            tuned = tuned_orbits(data)
            for att in ("free_wave", "compliant"):
                ebm, _ = run_ebm(study, dict(study.ebm_block or {}, attachment=att,
                                             wind_speed=[0.99 * speed, 1.01 * speed],
                                             points=3))
                y_ebm = 1e3 * float(ebm.y_max[1])
                line += (f"\n  EBM ({att}) {y_ebm:.2f} mm (y/D {ebm.y_over_d[1]:.2f}), ratio "
                         f"{y / y_ebm:.3f}")
                for t in tuned:
                    y1 = 1e3 * t.displacement_max * r
                    e1 = 1e3 * ebm_at_frequency(study, t.frequency_hz, attachment=att)
                    line += (f"; nu = 1 at {t.frequency_hz:.4f} Hz: {y1:.2f} mm, EBM "
                             f"{e1:.2f} mm, ratio {y1 / e1:.3f}")
            print(line, flush=True)


if __name__ == "__main__":
    main()
