"""conductor: continuation of aeolian-vibration response of conductors with Stockbridge dampers.

The public Python API (see README, "Use from Python")::

    import conductor_cli as cc
    params = cc.ModelParams().with_values({"xi_s": 0.08, "c_d": 50.0})
    branches = cc.compute_families(cc.Case(params, omega_s_range=(300.0, 450.0)))
    study = cc.load_study("configs/damper_position.yaml")
    result = cc.run_study(study, "results/damper_position")

Names are imported on first use (PEP 562 ``__getattr__``), so ``import conductor_cli`` loads
no numpy, scipy, pandas or matplotlib.
"""

from __future__ import annotations

import os as _os
import sys as _sys
from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING

try:
    __version__ = version("conductor-vibration")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

# Bitwise-reproducible results on every backend: the engine runs single-threaded BLAS
# (threadpool_limits(1) around every job), and OpenBLAS rounds differently when it starts
# with several threads and is limited to one afterwards than when it starts with one
# (measured: the Aster 570 envelope's modes 100-110 differed in the last printed digits
# between the fork pool and dask workers, which start with OPENBLAS_NUM_THREADS=1;
# docs/performance.md Sec. 8g). So BLAS starts with one thread, unless the user set a
# number or numpy was loaded before this package (then it is too late).
if "numpy" not in _sys.modules:
    for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        _os.environ.setdefault(_name, "1")

#: public name -> module that defines it
_EXPORTS = {
    "Branch": "conductor_cli.engine.branch",
    "BranchStatus": "conductor_cli.engine.stepper",
    "Case": "conductor_cli.engine.case",
    "ConductorModel": "conductor_cli.model.equations",
    "Damper": "conductor_cli.model.params",
    "ModelParams": "conductor_cli.model.params",
    "ParameterError": "conductor_cli.model.params",
    "SolverSettings": "conductor_cli.engine.settings",
    "Study": "conductor_cli.study.schema",
    "UserInputError": "conductor_cli.study.errors",
    "Families": "conductor_cli.engine.families",
    "compute_families": "conductor_cli.engine.families",
    "compute_map": "conductor_cli.engine.codim2.map",
    "continue_peak": "conductor_cli.engine.codim2.peak",
    "PeakCurve": "conductor_cli.engine.codim2.peak",
    "TwoParameterMap": "conductor_cli.engine.codim2.map",
    "cross_check_point": "conductor_cli.checks.validation",
    "key_table": "conductor_cli.model.params",
    "load_study": "conductor_cli.study.schema",
    "natural_frequencies": "conductor_cli.model.modal",
    "parse_study": "conductor_cli.study.schema",
    "run_study": "conductor_cli.study.runner",
    "simulate": "conductor_cli.engine.time_integration",
    "simulate_to_steady_state": "conductor_cli.engine.time_integration",
    "table1_params": "conductor_cli.model.params",
}

__all__ = [
    "Branch",
    "BranchStatus",
    "Case",
    "ConductorModel",
    "Damper",
    "Families",
    "ModelParams",
    "ParameterError",
    "SolverSettings",
    "Study",
    "UserInputError",
    "compute_families",
    "compute_map",
    "continue_peak",
    "PeakCurve",
    "TwoParameterMap",
    "cross_check_point",
    "key_table",
    "load_study",
    "natural_frequencies",
    "parse_study",
    "run_study",
    "simulate",
    "simulate_to_steady_state",
    "table1_params",
    "__version__",
]

if TYPE_CHECKING:  # static analysers see the real objects
    from conductor_cli.checks.validation import cross_check_point
    from conductor_cli.engine.branch import Branch
    from conductor_cli.engine.case import Case
    from conductor_cli.engine.codim2.map import TwoParameterMap, compute_map
    from conductor_cli.engine.codim2.peak import PeakCurve, continue_peak
    from conductor_cli.engine.families import Families, compute_families
    from conductor_cli.engine.settings import SolverSettings
    from conductor_cli.engine.stepper import BranchStatus
    from conductor_cli.engine.time_integration import simulate, simulate_to_steady_state
    from conductor_cli.model.equations import ConductorModel
    from conductor_cli.model.modal import natural_frequencies
    from conductor_cli.model.params import (
        Damper,
        ModelParams,
        ParameterError,
        key_table,
        table1_params,
    )
    from conductor_cli.study.errors import UserInputError
    from conductor_cli.study.runner import run_study
    from conductor_cli.study.schema import Study, load_study, parse_study


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'conductor_cli' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
