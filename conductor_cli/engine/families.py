"""All periodic-orbit families of one parameter point that meet an omega_s range, labelled.

Starts, in this order:

(a) every Hopf bifurcation of the trivial state in the range (``hopf.find_hopf_points``): the
    first orbit has lock-in amplitude ``settings.hopf_amplitude`` and is corrected with
    omega_s free; the branch is traced towards growing amplitude. A branch that returns to zero
    amplitude ends at the Hopf point it reaches, and that Hopf point starts no second branch.
    A start whose correction fails, or lands outside the search window, is recorded and
    retried at a tenth of the amplitude (down to the default 1e-3).
(b) time-integration starts at given omega_s values (``start_omega_s``): integrate from a
    small perturbation until the lock-in amplitude settles, correct one period by harmonic
    balance and trace both ways. An integration stopped by its time limit is continued (up
    to ``TIME_INTEGRATION_STAGES``) before the start counts as failed. A start that lands on
    an already traced branch is recorded as a duplicate.
(c) every Hopf point of the trivial state outside the range but inside the search window
    [lo / SEARCH_WINDOW_FACTOR, hi * SEARCH_WINDOW_FACTOR], nearest the range first: traced
    in the window, reported from where it enters the range (a located point at the edge);
    a branch that never meets the range, or that is one of the branches already traced, is
    recorded and dropped.
(d) when (a)-(c) gave no stable lock-in branch (a branch labelled ``lock-in`` with a stable
    orbit) and no branch ended abnormally (then the result is incomplete anyway): starts
    chosen from the linearised structure (``lock_in.lock_in_starts``: omega_s* where the
    shedding frequency meets the lock-in mode's damped natural frequency, then
    margins of 1 % and 3 % either side). At each, first the backbone seeds: the lock-in
    mode moving harmonically at a ladder of amplitudes (``lock_in.BACKBONE_LADDERS``: the
    next, shifted ladder while none gave a stable orbit; the other beam modes at rest) at the
    response frequency of the one-mode harmonic balance of its row (mid-plane stretching
    and the wake's lift, ``lock_in.lock_in_response_frequency``), the wake locked to it,
    corrected at that fixed omega_s; every distinct orbit is traced (stable ones first).
    Then the fixed-amplitude seeds (ladder ``lock_in.SEED_FORCING``, the guess at omega =
    omega_s corrected with the amplitude fixed and omega_s free; stable ones first). At
    omega_s*, when no seed traced a stable orbit: the carried seeds (orbits of another basis
    of the same job: the one-mode probe's orbit that centred an orbit window, the first
    pass's stable orbits for a widened one; ``lock_in.seed_guess``), then the
    backbone ladders again with the other beam modes in their linear response
    (``lock_in.with_linear_response``), then with mode j + 1 or j - 1 moving with mode j so
    that the dampers stand still (``lock_in.with_node_partner``), each only while the ones
    before traced no stable orbit, and last a time-integration start as (b).
    Until one traces a stable lock-in branch. They are recorded with kind ``lock_in`` (and
    ``seed`` backbone or harmonic_balance).
(e) when no start is given and (a)-(d) found no branch: a time-integration start at the
    range midpoint, as (b).

Every start has a :class:`StartRecord`; the result (:class:`Families`) is ``incomplete``
when a start failed or a branch ended abnormally (``max_points``, ``step_min``,
``end_failed``), so that the study layer can say so. Families born beyond the search window,
and parts of a branch that leave the range and come back, are not sought.

Labels (:func:`family_label`): a branch is ``lock-in`` when, at its largest amplitude, the
response frequency is nearer the lock-in mode's damped natural frequency (the structure's
own, :func:`lock_in_damped_frequency`) than the shedding frequency omega_s (the wake
oscillator's own); otherwise ``wake``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from conductor_cli.engine.branch import Branch, join_two_sided, trace_branch, trace_two_sided
from conductor_cli.engine.case import Case
from conductor_cli.engine.hopf import HopfPoint, find_hopf_points, hopf_initial_coefficients
from conductor_cli.engine.lock_in import (
    BACKBONE_GUESSES,
    BACKBONE_LADDERS,
    BACKBONE_NEWTON_ITERATIONS,
    SEED_FORCING,
    LockInSeed,
    guess_in_form,
    lock_in_orbit_guess,
    lock_in_response_frequency,
    lock_in_seed,
    lock_in_starts,
    seed_guess,
)
from conductor_cli.engine.problem import OrbitPoint, PeriodicOrbitProblem
from conductor_cli.engine.progress import Progress
from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.modal import natural_frequencies
from conductor_cli.model.params import ModelParams

SEARCH_WINDOW_FACTOR = 2.0
TIME_INTEGRATION_STAGES = (20.0, 200.0)  # cumulative integration time limits of a start
#: the first, loose settling of a time-integration start, one integration continued through
#: the remaining-change tolerances "tols" in turn: the harmonic-balance correction of its last
#: period at each is accepted when it is a stable orbit (else the strict stages run)
LOOSE_SETTLE = {"tols": (1e-2, 1e-3, 1e-4), "rtol": 1e-7, "atol": 1e-10}
MIN_RETRY_AMPLITUDE = 1e-3
BEAM_PART_MIN = 1e-3  # beam share of an eigenvector's displacement below which it is a damper's


class StartStatus(StrEnum):
    TRACED = "traced"
    DUPLICATE = "duplicate"
    OUTSIDE_RANGE = "outside_range"
    FAILED = "failed"
    #: an optional start (a carried seed) that reached no new stable orbit: not traced, and
    #: not a failure of the job (the starts after it run)
    NO_NEW_STABLE_ORBIT = "no_new_stable_orbit"


class ResultStatus(StrEnum):
    COMPLETE = "complete"
    INCOMPLETE = "incomplete"


@dataclass(frozen=True)
class StartRecord:
    """One start: ``kind`` 'hopf' or 'time_integration', where, what became of it (``status``,
    ``reason``), ``branch`` the id of the branch it started (None unless traced), ``detail``
    what was tried (amplitudes, integration stages)."""

    kind: str
    omega_s: float
    status: StartStatus
    reason: str = ""
    branch: int | None = None
    detail: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "omega_s": self.omega_s, "status": str(self.status),
                "reason": self.reason, "branch": self.branch, **self.detail}


@dataclass(frozen=True)
class Families:
    """The result of :func:`compute_families`: a sequence of :class:`Branch` (iterate, index,
    ``len``) with ``starts`` (every start tried), ``status`` (``incomplete`` when a start
    failed or a branch ended abnormally) and ``reasons`` (why it is incomplete)."""

    branches: tuple[Branch, ...]
    starts: tuple[StartRecord, ...]
    status: ResultStatus
    reasons: tuple[str, ...] = ()
    search_window: tuple[float, float] | None = None
    switches: tuple = ()  # branch_switching.SwitchRecord per BP/PD switched (case.switch_branches)

    def __iter__(self) -> Iterator[Branch]:
        return iter(self.branches)

    def __len__(self) -> int:
        return len(self.branches)

    def __getitem__(self, index):
        return self.branches[index]

    @property
    def complete(self) -> bool:
        return self.status == ResultStatus.COMPLETE

    basis: dict[str, Any] = field(default_factory=dict)
    #: the model the families were traced in (a case's own, or its window re-centred on the
    #: orbit: engine/orbit_window.py)
    params: ModelParams | None = None

    def metadata(self) -> dict[str, Any]:
        out = {"status": str(self.status), "reasons": list(self.reasons),
               "starts": [s.to_dict() for s in self.starts],
               "search_window": list(self.search_window or ()), "basis": dict(self.basis)}
        if self.switches:
            out["switches"] = [s.to_dict() for s in self.switches]
        return out


# -- labels ----------------------------------------------------------------------------------
def lock_in_natural_frequency(params: ModelParams) -> float:
    """omega_n,j: natural frequency of the mode with the largest lock-in modal content."""
    modal = natural_frequencies(params)
    j = params.lock_in_index
    candidates = np.where(modal.damper_fraction < 0.5)[0]
    if candidates.size == 0:
        candidates = np.arange(len(modal))
    c = candidates[np.argmax(np.abs(modal.shapes[j, candidates]))]
    return float(modal.omega[c])


def lock_in_damped_frequency(params: ModelParams, omega_s: float) -> float:
    """|Im lambda| of the structure's (beam and dampers, wake removed) eigenvalue pair whose
    eigenvector has the largest lock-in modal content relative to its beam part: the damped
    natural frequency of the lock-in mode at the shedding frequency omega_s (the structure's
    linear part includes the fluid damping, which grows with omega_s; nondimensional). The
    structure is x' = A_s x with A_s the trivial-state Jacobian without the wake rows and
    columns (q, q')."""
    model = ConductorModel(params)
    A = model.jacobian(np.zeros(model.n_states), omega_s)
    keep = [i for i in range(model.n_states) if i not in (model.iq, model.iqd)]
    lam, vec = np.linalg.eig(A[np.ix_(keep, keep)])
    upper = lam.imag > 0
    lam, vec = lam[upper], vec[:, upper]
    beam = np.linalg.norm(vec[: model.N], axis=0)
    content = np.abs(vec[model.j]) / np.where(beam > 0, beam, 1.0)
    # a pair whose displacement is (nearly) all in the dampers is not the lock-in mode, even
    # when its tiny beam part is all mode j (always so in a one-mode window)
    moving = np.linalg.norm(vec[: model.N + model.n], axis=0)
    content[beam <= BEAM_PART_MIN * moving] = -1.0
    # ties (a one-mode window: every pair's beam part is all mode j): the largest beam share
    share = np.where(content >= content.max() * (1.0 - 1e-9), beam / moving, -1.0)
    return float(abs(lam[int(np.argmax(share))].imag))


def frequency_slope_at_peak(branch: Branch) -> float:
    """d omega / d omega_s at the branch's largest amplitude (finite differences along it)."""
    df = branch.data
    k = int(df["amplitude"].to_numpy().argmax())
    lo, hi = max(k - 1, 0), min(k + 1, len(df) - 1)
    dws = df["omega_s"].iloc[hi] - df["omega_s"].iloc[lo]
    dw = df["omega"].iloc[hi] - df["omega"].iloc[lo]
    return float(dw / dws) if dws != 0 else 0.0


def family_label(branch: Branch, params: ModelParams) -> str:
    """'lock-in' when at the amplitude peak |omega - omega_d| < |omega - omega_s| (the response
    sits nearer the structure's damped frequency omega_d, :func:`lock_in_damped_frequency`
    at the peak's omega_s, than the wake's own frequency), 'wake' when it follows the
    shedding frequency."""
    if len(branch.points) < 2:
        return "lock-in"
    peak = max(branch.points, key=lambda p: p.observables.amplitude)
    omega = peak.observables.omega
    damped = lock_in_damped_frequency(params, peak.omega_s)
    locked = abs(omega - damped) < abs(omega - peak.omega_s)
    return "lock-in" if locked else "wake"


# -- truncation of the discretisation ---------------------------------------------------------
def edge_modes(params: ModelParams) -> tuple[int, ...]:
    """Positions (in the basis) of the modes at the edges of a mode window, the lock-in mode
    excluded: the lowest (unless the window starts at mode 1) and the highest. Empty for a
    one-mode window and for the full basis 1..N, which has no lower edge and whose top mode
    is not checked here (its truncation is the paper's, docs/model.md Sec. 6)."""
    modes = params.mode_numbers
    if len(modes) < 2 or modes[0] == 1:
        return ()
    return tuple(k for k in (0, len(modes) - 1) if k != params.lock_in_index)


#: the damper attachment error above which a basis is not converged (status
#: basis_unconverged, study/statuses.py; an orbit window is widened once above it). A chosen
#: threshold: 5 % of the damper point's motion is about 10 % of the damper's power
DAMPER_ATTACHMENT_ERROR_MAX = 0.05
#: largest number of orbit frequencies the attachment error is evaluated at
CHECK_FREQUENCIES_MAX = 25
#: backbone seeds' Newton stops (Families._seed_abandon): an update this many times the
#: iterate diverges; an iterate this close (relative) to a found orbit converges to it
SEED_DIVERGED = 1e3
SEED_DUPLICATE = 1e-4


def _check_frequencies(omegas) -> np.ndarray | None:
    """The stable orbits' own frequencies (thinned evenly to CHECK_FREQUENCIES_MAX, the band's
    two ends always in), where the damper attachment error is evaluated: not a uniform grid
    over the band, which could fall on a pole of the omitted modes' compliance where no orbit
    is, or step over one where an orbit is."""
    if not omegas:
        return None
    u = np.unique(np.asarray(omegas, dtype=float))
    if u.size > CHECK_FREQUENCIES_MAX:
        u = u[np.unique(np.round(np.linspace(0, u.size - 1, CHECK_FREQUENCIES_MAX)).astype(int))]
    return u


def own_band(params: ModelParams) -> tuple[float, float] | None:
    """The lock-in mode's own frequency band for a mode window (None for the full basis
    1..N): half the bare spacing to each neighbour around the lock-in mode's natural frequency
    with the dampers (:func:`lock_in_natural_frequency` of the window, with its residual
    modes when it has them),

        omega_n,j - (Omega_j - Omega_{j-1})/2  ..  omega_n,j + (Omega_{j+1} - Omega_j)/2,

    Omega_i = i pi sqrt((i pi)^2 + 2 s^2) (Omega_0 = 0; the neighbours are taken as shifted by
    the dampers as much as j). An orbit of a window outside it vibrates nearer a neighbouring
    mode's frequency than mode j's: that neighbour, resonant there, is a lock-in mode of its
    own (its own job in an envelope), and a window around j does not represent it. (The
    published damper at 1 m lowers the Aster 570 lock-in frequencies by 0.46 % at j = 100,
    about half the spacing there.)"""
    modes = params.mode_numbers
    if modes == tuple(range(1, len(modes) + 1)):
        return None
    j = params.lock_in_mode

    def om(i: int) -> float:
        k = i * math.pi
        return k * math.sqrt(k * k + 2.0 * params.s**2) if i > 0 else 0.0

    centre = lock_in_natural_frequency(params)
    return centre - 0.5 * (om(j) - om(j - 1)), centre + 0.5 * (om(j + 1) - om(j))


def basis_check(problem: PeriodicOrbitProblem, branches: Sequence[Branch]) -> dict[str, Any]:
    """How much of each traced orbit sits at the truncation of the discretisation:

    harmonic_ratio   max over orbits of |c_H(w_j)| / |c_1(w_j)|, the last harmonic of the
                     lock-in coordinate against its first (c_h = (a_h, b_h))
    edge_mode_ratio  max over orbits and edge modes (:func:`edge_modes`) of
                     sum_k |C_edge,k| / sum_k |C_j,k| over the harmonics k >= 1 (each sum an
                     upper bound of max_theta |w|; None when there is no edge: a one-mode
                     window or the full basis; kept with residual modes, which condense the
                     omitted modes at the dampers only)
    stable_omega_band  [lowest, highest] response frequency of the stable orbits (None: none)
    damper_compliance_share, damper_attachment_error  :func:`damper_compliance_share`
                     and :func:`damper_attachment_error` at the stable orbits' frequencies
                     (:func:`_check_frequencies`; all orbits when no stability is known)
    own_band         a window's :func:`own_band` (nondimensional omega; None: full basis)
    beyond_own_band  how many stable orbits of a window lie outside its own band (for
                     information: the lock-in orbits of a strongly locked wake sit a few
                     spacings above the linear frequency, where the attachment error above
                     measures what the window misses)

    A large ratio means the truncated harmonics or the modes beyond the window would carry
    a comparable share: the basis is not converged for that orbit."""
    hb, params = problem.hb, problem.model.params
    j, H = params.lock_in_index, hb.harmonics
    edges = edge_modes(params)
    band = own_band(params)
    harmonic = 0.0
    edge = 0.0 if edges else None
    omegas = []
    beyond = 0
    for b in branches:
        for p in b.points:
            C, omega = hb.split(p.z)
            obs, fl = getattr(p, "observables", None), getattr(p, "floquet", None)
            inside = band is None or band[0] <= omega <= band[1]
            if (obs is None or obs.amplitude > 0) and (fl is None or fl.stable):
                omegas.append(float(omega))  # the stable orbits: the answer a job gives
                beyond += not inside
            first = math.hypot(C[j, 1], C[j, 2])
            if first <= 0:
                continue
            harmonic = max(harmonic, math.hypot(C[j, 2 * H - 1], C[j, 2 * H]) / first)
            if edges:
                sizes = np.abs(C[list(edges) + [j], 1:]).sum(axis=1)  # bounds of max |w|
                edge = max(edge, float(sizes[:-1].max() / sizes[-1]))
    band_omegas = _check_frequencies(omegas)
    return {"harmonic_ratio": harmonic, "edge_mode_ratio": edge,
            "stable_omega_band": [min(omegas), max(omegas)] if omegas else None,
            "edge_modes": [params.mode_numbers[k] for k in edges],
            "own_band": list(band) if band is not None else None,
            "beyond_own_band": beyond if band is not None else None,
            "damper_compliance_share": damper_compliance_share(params, band_omegas),
            "damper_attachment_error": damper_attachment_error(params, band_omegas),
            "residual_modes": bool(params.residual_modes)}


def missing_compliance(params: ModelParams, res, p: int, omegas: np.ndarray):
    """(G_0(xi_p, xi_p), R_C,p(omega) - R_psi,p(omega) for each omega): the bare span's static
    compliance at damper p and the compliance there that the basis misses, the omitted sine
    modes' less the residual modes' ``res`` (None: no residual modes)."""
    from conductor_cli.model.residual_modes import omitted_compliance

    total, omitted = omitted_compliance(params.mode_numbers, params.s, params.dampers[p].xi_s,
                                        omegas)
    if res is not None:
        phi = res.at_dampers[p]
        omitted = omitted - (2.0 * phi**2 / (res.stiffness[None, :]
                                             - omegas[:, None] ** 2)).sum(axis=1)
    return total, omitted


def damper_compliance_share(params: ModelParams, omegas=None) -> float | None:
    """min over the dampers p (and the frequencies ``omegas``) of the share of the bare span's
    compliance at the damper point that the basis holds:

        1 - |R_C,p(omega) - R_psi,p(omega)| / G_0(xi_p, xi_p),
        R_C,p(omega) = sum_{i not in basis} 2 sin^2(i pi xi_p) / (K_i - omega^2)
                     (the omitted sine modes; K_i = (i pi)^4 + 2 s^2 (i pi)^2)
        R_psi,p(omega) = sum_r 2 psi_r(xi_p)^2 / (Lambda_r - omega^2)
                     (the residual modes, model/residual_modes.py; 0 without them)

    with G_0 the full static compliance (closed form, model/residual_modes.py:
    static_green). Without residual modes and ``omegas`` this is the static share
    sum_{i in basis} sin^2(i pi xi_p)/K_i over the full sum; with residual modes and no
    ``omegas`` it is taken at their reference frequency, where it is 1 by construction, so
    :func:`basis_check` passes the traced orbits' frequencies. A damper near a clamp
    (xi_p << 1) moves with sum_i w_i sin(i pi xi_p), whose terms grow like i pi xi_p up to
    i ~ 1/xi_p: the omitted modes respond to the damper force and make its attachment more
    compliant. Measured on the Aster 570 case (damper at 1 m of 350 m), static share: the
    lock-in amplitude's error against N = 2048 is 16 % for the one-mode window (share
    0.006), 2.7 % at N = 200 (0.83), 0.26 % at N = 1024 (0.98) (docs/performance.md
    Sec. 6). None without dampers."""
    from conductor_cli.model.residual_modes import residual_modes_of

    if not params.dampers:
        return None
    res = residual_modes_of(params) if params.residual_modes else None
    if omegas is None:
        omegas = [0.0] if res is None else [res.omega_r]
    omegas = np.atleast_1d(np.asarray(omegas, dtype=float))
    shares = []
    for p, d in enumerate(params.dampers):
        xi = min(d.xi_s, 1.0 - d.xi_s)
        if xi <= 0.0:
            continue
        total, omitted = missing_compliance(params, res, p, omegas)
        if total > 0.0:
            shares.append(1.0 - float(np.max(np.abs(omitted))) / total)
    return min(shares) if shares else None


def damper_dynamic_stiffness(damper, omega: float) -> complex:
    """D(omega): the force it takes to move a damper of the model, per unit displacement of its
    point at frequency omega (F = D y, the conductor receiving -F; nondimensional, the
    model's normalisation): in-span mass alpha_1 and the suspended mass alpha_2 on
    k + i omega c_d (the cubic spring left out, as in the linearisation)::

        D = -alpha_1 omega^2 - alpha_2 omega^2 (k + i omega c) / (k + i omega c - alpha_2 omega^2)
    """
    kc = damper.k + 1j * omega * damper.c_d
    return (-damper.alpha_1 * omega**2
            - damper.alpha_2 * omega**2 * kc / (kc - damper.alpha_2 * omega**2))


def damper_attachment_error(params: ModelParams, omegas) -> float | None:
    """max over the damper positions and the frequencies ``omegas`` of |D_p(omega) dR_p(omega)|:
    the relative error of a damper point's motion from the compliance the basis misses,
    dR_p = R_C,p - R_psi,p (:func:`damper_compliance_share`'s terms; the basis moves the point
    by y = y_free / (1 + D R), so a missing dR changes it by about D dR), D_p the summed
    dynamic stiffness of the dampers at that point (:func:`damper_dynamic_stiffness`). A
    negligible damper gives ~0 whatever the basis; the published damper at 1 m of the
    Aster 570 span in a one-mode window without residual modes gives 0.3 at 1 m/s. None
    without dampers or frequencies."""
    from conductor_cli.model.residual_modes import residual_modes_of

    omegas = np.atleast_1d(np.asarray(omegas if omegas is not None else [], dtype=float))
    if not params.dampers or omegas.size == 0:
        return None
    res = residual_modes_of(params) if params.residual_modes else None
    worst = 0.0
    done: list[float] = []
    for p, d in enumerate(params.dampers):
        if any(abs(d.xi_s - x) <= 1e-12 for x in done):
            continue
        done.append(d.xi_s)
        if not 0.0 < d.xi_s < 1.0:
            continue
        _, omitted = missing_compliance(params, res, p, omegas)
        D = np.array([sum(damper_dynamic_stiffness(q, w) for q in params.dampers
                          if abs(q.xi_s - d.xi_s) <= 1e-12) for w in omegas])
        worst = max(worst, float(np.max(np.abs(D * omitted))))
    return worst


# -- orbits on traced branches ---------------------------------------------------------------
def orbits_at(
    problem: PeriodicOrbitProblem, branches: Sequence[Branch], omega_s: float,
    with_floquet: bool = True,
):
    """Every traced orbit at ``omega_s``: for each branch segment that brackets it, the nearer
    end's orbit corrected there (harmonic balance, fixed omega_s). Yields (branch, OrbitPoint);
    segments whose correction fails are skipped."""
    for b in branches:
        pts = [p for p in b.points if p.observables.amplitude > 0]
        for a, c in zip(pts[:-1], pts[1:], strict=False):
            if not min(a.omega_s, c.omega_s) <= omega_s <= max(a.omega_s, c.omega_s):
                continue
            near = a if abs(a.omega_s - omega_s) <= abs(c.omega_s - omega_s) else c
            z, ok, _ = problem.correct_fixed(near.z, omega_s)
            if ok:
                yield b, problem.make_point(np.concatenate([z, [omega_s]]),
                                            with_floquet=with_floquet)


def _on_existing_branch(
    problem: PeriodicOrbitProblem, branches: Sequence[Branch], point: OrbitPoint
) -> bool:
    """True if the orbit ``point`` lies on a traced branch (amplitude within 1e-6 relative of
    an orbit of :func:`orbits_at` at its omega_s)."""
    amp = point.observables.amplitude
    return any(
        abs(p.observables.amplitude - amp) <= 1e-6 * max(amp, 1e-300)
        for _, p in orbits_at(problem, branches, point.omega_s, with_floquet=False)
    )


# -- time-integration starts -----------------------------------------------------------------
def orbit_from_time_integration(
    problem: PeriodicOrbitProblem, omega_s: float,
    stages: Sequence[float] = TIME_INTEGRATION_STAGES,
):
    """Integrate to (near) steady state at omega_s and correct the last period by harmonic
    balance; when the correction fails, continue the integration from where it stopped to the
    next cumulative time limit of ``stages`` and try again. Returns (OrbitPoint or None, info
    dict with one entry per stage)."""
    from conductor_cli.engine.time_integration import simulate_to_steady_state

    # at a fixed omega_s the lift is a constant, also under wind-speed scaling
    params = problem.model.params.with_values(f_L=problem.model.lift(omega_s)[0],
                                              lift_reference_omega_s=None)
    info: dict[str, Any] = {"kind": "time_integration", "omega_s": float(omega_s),
                            "stages": []}
    point = _loose_settled_orbit(problem, params, omega_s, info)
    if point is not None:
        return point, info
    x0, t_done = None, 0.0
    for limit in stages:
        steady = simulate_to_steady_state(params, omega_s, x0=x0, rtol=1e-9, atol=1e-12,
                                          max_time=limit - t_done, tol=1e-6, keep_periods=1,
                                          samples_per_period=problem.hb.n_samples)
        point = _corrected_period(problem, steady, omega_s)
        info["stages"].append({"max_time": float(limit), "status": steady.status,
                               "reason": steady.reason, "corrected": point is not None})
        info.update(status=steady.status, reason=steady.reason, corrected=point is not None)
        if point is not None or steady.status == "integration_failed":
            return point, info
        x0, t_done = steady.final_state, t_done + steady.t_final
    return None, info


def _loose_settled_orbit(problem: PeriodicOrbitProblem, params: ModelParams, omega_s: float,
                         info: dict[str, Any]):
    """The stable orbit at omega_s from a loosely settled integration (issue 14 speed):
    integrate from the default small perturbation (rtol LOOSE_SETTLE["rtol"]) until the
    remaining relative change of amplitude and period is below the first of
    LOOSE_SETTLE["tols"], then correct the last period by harmonic balance (Newton to the
    solver's tolerance, so the orbit is the harmonic-balance solution, not the integrated
    transient). Accepted only when the correction converges to a stable orbit (Floquet);
    otherwise the same integration continues from where it stopped to the next tolerance
    and corrects again, all within the first stage's time. None when no tolerance gives a
    stable orbit: the strict stages then run from the start as before. Each attempt is
    recorded in info["stages"] with ``loose`` true.

    A slowly growing transient can pass the remaining-change test long before it settles
    (the test extrapolates the last cycles' changes geometrically): mode 112 of the Aster
    570 band at x_s = 0.5 m passed 1e-2 after 818 cycles at 65 % of its final amplitude,
    where the correction failed; 1477 cycles further (at 3e-3) it converged to the stable
    orbit, which the strict stage found after 6716 cycles from the start (docs/performance.md
    Sec. 8o)."""
    from conductor_cli.engine.time_integration import simulate_to_steady_state

    x0, t_done = None, 0.0
    for tol in LOOSE_SETTLE["tols"]:
        steady = simulate_to_steady_state(params, omega_s, x0=x0, rtol=LOOSE_SETTLE["rtol"],
                                          atol=LOOSE_SETTLE["atol"],
                                          max_time=TIME_INTEGRATION_STAGES[0] - t_done,
                                          tol=tol, keep_periods=1,
                                          samples_per_period=problem.hb.n_samples)
        point = _corrected_period(problem, steady, omega_s) if steady.converged else None
        stable = point is not None and point.floquet is not None and bool(point.floquet.stable)
        info["stages"].append({"max_time": float(TIME_INTEGRATION_STAGES[0]), "loose": True,
                               "tol": tol, "status": steady.status, "reason": steady.reason,
                               "corrected": point is not None, "stable": stable})
        if stable:
            info.update(status=steady.status, reason=steady.reason, corrected=True)
            return point
        if not steady.converged:  # the time is up, or the integration failed
            return None
        x0, t_done = steady.final_state, t_done + steady.t_final
    return None


def _corrected_period(problem: PeriodicOrbitProblem, steady, omega_s: float):
    """The last integrated period resampled, Fourier-transformed and corrected by harmonic
    balance at fixed omega_s; None when there is no period or the correction fails."""
    from scipy.integrate import solve_ivp

    from conductor_cli.engine.time_integration import time_rhs

    if not np.isfinite(steady.period):
        return None
    hb, model, period = problem.hb, problem.model, steady.period
    times = period * np.arange(hb.n_samples) / hb.n_samples
    sol = solve_ivp(time_rhs(model, omega_s), (0.0, period), steady.final_state,
                    method="DOP853", rtol=1e-11, atol=1e-13, t_eval=times)
    C = hb.fix_phase(hb.coefficients_from_samples(sol.y))
    z, ok, _ = problem.correct_fixed(hb.join(C, 2.0 * np.pi / period), omega_s)
    return problem.make_point(np.concatenate([z, [omega_s]])) if ok else None


# -- the job ---------------------------------------------------------------------------------
def compute_families(case: Case, progress: Progress | None = None) -> Families:
    """Trace every periodic family of ``case.params`` that meets ``case.omega_s_range``; see
    the module docs. ``progress`` receives a ProgressEvent after each continuation point.
    A case with a parameter axis (``case.axis`` a model key at the fixed ``case.omega_s``)
    is computed by :func:`conductor_cli.engine.parameter_families.compute_parameter_families`."""
    if case.axis != "omega_s":
        from conductor_cli.engine.parameter_families import compute_parameter_families

        return compute_parameter_families(case, progress)
    # The systems are small (tens to hundreds of unknowns): multithreaded BLAS only adds
    # overhead, and on a loaded 2-core machine its spinning threads slow lu_factor ~100x
    # (0.68 s vs 78 s measured for configs/two_dampers.yaml). Parallelism comes from the
    # runner's processes instead.
    with threadpool_limits(limits=1):
        record, seeds = None, ()
        if case.orbit_window:
            from conductor_cli.engine.orbit_window import orbit_centred_case_and_seed

            case, record, seed = orbit_centred_case_and_seed(case)
            seeds = () if seed is None else (seed,)
        # an orbit window's pass may be replaced by a wider one: its span maxima (the
        # observables' costliest part, used by no decision) wait for the pass that is kept
        search = _FamilySearch(case, progress, defer_span=record is not None, seeds=seeds)
        result = search.run()
        if record is not None:
            from conductor_cli.engine.orbit_window import widened_case

            wider = widened_case(case, result, record, DAMPER_ATTACHMENT_ERROR_MAX)
            if wider is not None:
                seeds = stable_orbit_seeds(search, result.branches)
                case, record = wider
                search = _FamilySearch(case, progress, defer_span=True, seeds=seeds)
                result = search.run()
            result = _with_span_maxima(search.problem, result)
        basis = result.basis if record is None else {**result.basis, "orbit_window": record}
        return replace(result, basis=basis, params=case.params)


def _with_span_maxima(problem: PeriodicOrbitProblem, result: Families) -> Families:
    """``result`` with the span maximum of every orbit that was traced without it
    (:meth:`PeriodicOrbitProblem.with_span_maximum`)."""
    branches = tuple(replace(b, points=tuple(problem.with_span_maxima(b.points)))
                     for b in result.branches)
    return replace(result, branches=branches)


def stable_orbit_seeds(search: _FamilySearch, branches: Sequence[Branch]
                       ) -> tuple[LockInSeed, ...]:
    """The :class:`lock_in.LockInSeed` of every branch of ``search`` with a stable orbit
    (the lock-in labelled ones first): its stable orbit nearest in omega_s to the first
    lock-in start (or to the range's middle when there is none), to start the same families
    in a wider basis."""
    params = search.problem.model.params
    starts = lock_in_starts(params, search.range, search_window=search.window)
    target = starts[0] if starts else 0.5 * sum(search.range)
    seeds = []
    for b in sorted(branches, key=lambda b: family_label(b, params) != "lock-in"):
        stable = [p for p in b.points if p.regular and p.floquet is not None
                  and p.floquet.stable and p.observables.amplitude > 0]
        if stable:
            near = min(stable, key=lambda p: abs(p.omega_s - target))
            seeds.append(lock_in_seed(search.problem, near.z, near.omega_s))
    return tuple(seeds)


def lock_in_probe(case: Case) -> LockInSeed | None:
    """The first stable backbone seed at the first lock-in start of ``case``
    (:func:`lock_in.lock_in_starts`; the seeds of BACKBONE_LADDERS in order, stopping at
    the first stable orbit), without tracing, as a :class:`lock_in.LockInSeed`: where the
    lock-in orbit vibrates, and a start for it in another basis. None when there is no
    start or no stable seed."""
    with threadpool_limits(limits=1):
        search = _FamilySearch(case, None, defer_span=True)  # (no span maxima needed)
        starts = lock_in_starts(case.params, search.range, search_window=search.window)
        seeds = search._ladder_seeds(starts[0], first_stable=True) if starts else []
        stable = [p for p, _ in seeds if p.floquet is not None and p.floquet.stable]
        if stable:
            return lock_in_seed(search.problem, stable[0].z, stable[0].omega_s)
    return None


def lock_in_orbit_frequency(case: Case) -> float | None:
    """The response frequency omega (nondimensional) of :func:`lock_in_probe`'s orbit: the
    first stable backbone seed at the first lock-in start of ``case``
    (:func:`lock_in.lock_in_starts`; the seeds of BACKBONE_LADDERS in order, stopping at
    the first stable orbit), without tracing: where the lock-in orbit vibrates. None when
    there is no start or no stable seed.

    Only an estimate for centring a mode window (:mod:`orbit_window`; the window is then
    checked by the damper attachment error and widened where it is not enough). On the
    Aster 570 envelope's 164 modes every probe's whole ladder reached one distinct orbit,
    so the first stable seed is the orbit the whole ladder kept (docs/performance.md Sec.
    8l); the seeds after it took 83 % of the probe's time. Where two stable orbits coexist
    at that start, the ladder (rising in amplitude) reaches the smaller one first, whose
    frequency then centres the window (the largest one did before); the attachment check
    of the traced family covers the other's frequencies."""
    seed = lock_in_probe(case)
    return None if seed is None else seed.omega


def search_window(omega_s_range: tuple[float, float]) -> tuple[float, float]:
    """[lo / SEARCH_WINDOW_FACTOR, hi * SEARCH_WINDOW_FACTOR]: where families are sought."""
    lo, hi = omega_s_range
    return lo / SEARCH_WINDOW_FACTOR, hi * SEARCH_WINDOW_FACTOR


class _FamilySearch:
    """The state of one job: the problem, the branches traced and the starts tried."""

    def __init__(self, case: Case, progress: Progress | None, defer_span: bool = False,
                 seeds: Sequence[LockInSeed] = ()):
        self.case, self.progress = case, progress
        self.seeds = tuple(seeds)  # orbits from another basis (:meth:`_carried_starts`)
        self.job_start = time.perf_counter()
        self.range = case.omega_s_range
        self.window = search_window(self.range)
        model = ConductorModel(case.params)
        self.problem = PeriodicOrbitProblem(model, case.settings,
                                            omega_ref=lock_in_natural_frequency(case.params),
                                            defer_span=defer_span)
        self.amp_index = model.lock_in_index * self.problem.hb.K + 1
        self.branches: list[Branch] = []
        self.starts: list[StartRecord] = []
        self.reached: list[HopfPoint] = []

    def run(self) -> Families:
        lo, hi = self.range
        model = self.problem.model
        inside = find_hopf_points(model, self.range)
        outside = [h for part in ((self.window[0], lo), (hi, self.window[1]))
                   for h in find_hopf_points(model, part)
                   if not lo <= h.omega_s <= hi]
        for hopf in inside:
            self._hopf_start(hopf, in_range=True)
        for ws in self.case.start_omega_s:
            self._time_integration_start(float(ws))
        for hopf in sorted(outside, key=lambda h: min(abs(h.omega_s - lo), abs(h.omega_s - hi))):
            self._hopf_start(hopf, in_range=False)
        if not self._has_stable_lock_in() and not any(b.status.abnormal
                                                      for b in self.branches):
            self._lock_in_starts()  # (an abnormal end makes the result incomplete already)
        if not self.case.start_omega_s and not self.branches:
            self._time_integration_start(0.5 * (lo + hi))
        branches = tuple(replace(b, family=family_label(b, self.problem.model.params))
                         for b in self.branches)
        switched, records = self._switch(branches)
        branches += switched
        found = self._has_stable_lock_in()  # a failed automatic start matters only then
        reasons = [f"start {s.kind} at omega_s={s.omega_s:.8g}: {s.reason}"
                   for s in self.starts if s.status == StartStatus.FAILED
                   and not (s.kind == "lock_in" and found)]
        reasons += [f"switch at the {r.kind} of branch {r.parent} (omega_s={r.omega_s:.8g}): "
                    f"{r.reason}" for r in records if r.status not in ("traced", "duplicate")]
        reasons += [f"branch {b.branch_id} ended with {b.status}: {b.reason}"
                    for b in branches if b.status.abnormal]
        status = ResultStatus.INCOMPLETE if reasons else ResultStatus.COMPLETE
        return Families(branches, tuple(self.starts), status, tuple(reasons), self.window,
                        tuple(records), basis=basis_check(self.problem, branches))

    def _switch(self, branches: tuple[Branch, ...]):
        """The branches switched at the BP and PD of ``branches`` (case.switch_branches)."""
        if not self.case.switch_branches:
            return (), []
        from conductor_cli.engine.branch_switching import switch_branches

        new, records = switch_branches(self.problem, branches, self.range, len(branches),
                                       search_range=self.window)
        return tuple(new), records

    # -- Hopf starts ---------------------------------------------------------------------
    def _was_reached(self, hopf: HopfPoint) -> bool:
        return any(abs(h.omega_s - hopf.omega_s) <= 1e-8 * hopf.omega_s
                   and abs(h.omega - hopf.omega) <= 1e-6 * hopf.omega for h in self.reached)

    def _first_orbit(self, hopf: HopfPoint, amplitude: float):
        """The first orbit off the Hopf point at lock-in amplitude ``amplitude``, corrected with
        omega_s free; None when the correction fails or lands outside the search window.
        Returns (OrbitPoint or None, a record of the attempt)."""
        problem, hb = self.problem, self.problem.hb
        C = hopf_initial_coefficients(hopf, problem.model.lock_in_index, hb.harmonics,
                                      amplitude)
        u, ok = problem.correct_fixed_amplitude(hb.join(C, hopf.omega), hopf.omega_s,
                                                self.amp_index, amplitude)
        inside = ok and self.window[0] <= u[-1] <= self.window[1]
        attempt = {"amplitude": amplitude, "corrected": bool(ok),
                   "omega_s": float(u[-1]) if ok else None, "in_search_window": bool(inside)}
        return (problem.make_point(u) if inside else None), attempt

    def _trace_from_hopf(self, hopf: HopfPoint, start: OrbitPoint, amplitude: float,
                         in_range: bool, info: dict):
        """The branch from a Hopf start, towards growing amplitude. A first orbit larger
        than MIN_RETRY_AMPLITUDE is traced both ways (no gap to the Hopf point); when neither
        way returns to this Hopf point (for one in the range) or one returns to another Hopf
        point, the start lay on another family: (None, reason)."""
        direction = np.zeros(self.problem.n)
        direction[self.amp_index] = 1.0
        kw = dict(branch_id=len(self.branches), start_info=info, progress=self.progress,
                  job_start=self.job_start, search_range=self.window)
        if amplitude <= MIN_RETRY_AMPLITUDE:
            prepend = [self.problem.hopf_orbit(hopf)] if in_range else None
            return trace_branch(self.problem, start, direction, self.range, prepend=prepend,
                                **kw)[0], ""
        fwd, back = trace_two_sided(
            lambda d, counted: trace_branch(self.problem, start, d, self.range,
                                            counted=counted, **kw)[0],
            direction, backward_first=True)
        ends = [b.hopf_end for b in (back, fwd) if b.hopf_end is not None]
        own = [e for e in ends if abs(e.omega_s - hopf.omega_s) <= 1e-8 * hopf.omega_s]
        if not own and (in_range or ends):
            found = ", ".join(f"{e.omega_s:.10g}" for e in ends) or "none"
            return None, ("the branch through the first orbit does not return to this Hopf "
                          f"point (Hopf ends: {found}): it lies on another family")
        return join_two_sided(fwd, back), ""

    def _hopf_start(self, hopf: HopfPoint, in_range: bool) -> None:
        """A branch from ``hopf``: first orbits at ``hopf_amplitude``, then a tenth of it (down
        to MIN_RETRY_AMPLITUDE) while they fail; every attempt is recorded."""
        if self._was_reached(hopf):
            return
        info = {"kind": "hopf", "omega_s": hopf.omega_s, "omega": hopf.omega}
        amplitude = self.problem.settings.hopf_amplitude
        attempts: list[dict] = []
        detail = {"omega": hopf.omega, "attempts": attempts}
        while True:
            start, attempt = self._first_orbit(hopf, amplitude)
            attempts.append(attempt)
            branch = None
            if start is not None:
                if len(attempts) > 1:
                    info["amplitude"] = amplitude
                branch, why = self._trace_from_hopf(hopf, start, amplitude, in_range, info)
                attempt["reason"] = why
            if branch is not None:
                break
            if amplitude <= MIN_RETRY_AMPLITUDE:
                self.starts.append(StartRecord(
                    "hopf", hopf.omega_s, StartStatus.FAILED, "no first orbit of this Hopf "
                    "point converged in the search window at any amplitude tried",
                    detail=detail))
                return
            amplitude = max(amplitude / 10.0, MIN_RETRY_AMPLITUDE)
        if branch.hopf_end is not None:
            self.reached.append(branch.hopf_end)
        self._keep(branch, StartRecord("hopf", hopf.omega_s, StartStatus.TRACED,
                                       detail=detail), check_duplicate=not in_range)

    def _keep(self, branch: Branch, record: StartRecord, check_duplicate: bool) -> None:
        """Keep ``branch`` unless it does not meet the range or (``check_duplicate``) it lies
        on a branch already kept; record the start either way."""
        regular = [p for p in branch.points if p.regular and p.observables.amplitude > 0]
        if not branch.points:
            status = (StartStatus.FAILED if branch.status.abnormal
                      else StartStatus.OUTSIDE_RANGE)
            self.starts.append(replace(record, status=status, reason=branch.reason))
        elif check_duplicate and regular and _on_existing_branch(
                self.problem, self.branches, regular[len(regular) // 2]):
            self.starts.append(replace(record, status=StartStatus.DUPLICATE,
                                       reason="lies on a branch already traced"))
        else:
            self.starts.append(replace(record, branch=branch.branch_id))
            self.branches.append(branch)

    # -- time-integration starts ---------------------------------------------------------
    def _has_stable_lock_in(self) -> bool:
        """True when a traced branch is labelled lock-in and has a stable orbit."""
        params = self.problem.model.params
        return any(family_label(b, params) == "lock-in"
                   and any(p.floquet is not None and p.floquet.stable for p in b.points)
                   for b in self.branches)

    def _has_stable_orbit(self) -> bool:
        """True when a traced branch has a stable orbit (any label)."""
        return any(p.floquet is not None and p.floquet.stable
                   for b in self.branches for p in b.points)

    def _lock_in_starts(self) -> None:
        """Starts (d): at each omega_s of ``lock_in_starts`` (the coincidence first), the
        backbone seeds (every distinct orbit of the amplitude ladder, stable ones first),
        then the fixed-amplitude harmonic-balance seeds (stable ones first); after each
        omega_s, stop when a stable lock-in branch is traced. At the coincidence, a
        time-integration start only when no seed traced a stable orbit there (it is the
        costly start: thousands of periods of a high mode). A seed on a branch already
        traced is skipped."""
        starts = lock_in_starts(self.problem.model.params, self.range,
                                search_window=self.window)
        for k, ws in enumerate(starts):
            self._trace_backbone_seeds(ws, self._ladder_seeds(ws))
            if self._has_stable_lock_in():
                return
            for point, forcing in self._harmonic_balance_seeds(ws):
                if _on_existing_branch(self.problem, self.branches, point):
                    continue
                self._trace_both_ways(point, StartRecord(
                    "lock_in", ws, StartStatus.TRACED,
                    detail={"seed": "harmonic_balance", "forcing": forcing,
                            "seed_omega_s": point.omega_s}),
                    {"kind": "lock_in", "omega_s": ws, "seed": "harmonic_balance"})
                if self._has_stable_lock_in():
                    return
            if k == 0 and not self._has_stable_orbit():
                for start in self._before_time_integration(ws):
                    start()
                    if self._has_stable_lock_in():
                        return
                    if self._has_stable_orbit():
                        break

    def _before_time_integration(self, omega_s: float):
        """The starts at the coincidence when no seed traced a stable orbit, in order, each
        only while the ones before traced none: the carried seeds, the backbone ladders in
        each guess form but "rest" (lock_in.BACKBONE_GUESSES), a time integration."""
        yield lambda: self._carried_starts(omega_s)
        for form in BACKBONE_GUESSES[1:]:
            yield lambda form=form: self._trace_backbone_seeds(
                omega_s, self._ladder_seeds(omega_s, form=form), form=form)
        yield lambda: self._time_integration_start(omega_s, kind="lock_in")

    def _trace_backbone_seeds(self, omega_s: float, seeds, form: str = "rest") -> None:
        """Trace each backbone seed (OrbitPoint, amplitude) of ``seeds`` both ways, skipping
        those on a branch already traced; recorded as lock-in starts (``seed`` backbone,
        with the guess form when it is not "rest")."""
        for point, amplitude in seeds:
            if _on_existing_branch(self.problem, self.branches, point):
                continue
            detail = {"seed": "backbone", "seed_amplitude": amplitude}
            if form != "rest":
                detail["guess"] = form
            self._trace_both_ways(point, StartRecord("lock_in", omega_s, StartStatus.TRACED,
                                                     detail=detail),
                                  {"kind": "lock_in", "omega_s": omega_s, "seed": "backbone"})

    def _ladder_seeds(self, omega_s: float, first_stable: bool = False, form: str = "rest"
                      ) -> list[tuple[OrbitPoint, float]]:
        """The backbone seeds at omega_s of BACKBONE_LADDERS in turn, in the guess form
        ``form`` (lock_in.BACKBONE_GUESSES), the next ladder only while none so far gave a
        stable orbit; with ``first_stable`` the seeds up to the first stable orbit only (in
        ladder order: :func:`lock_in_orbit_frequency`)."""
        seeds: list[tuple[OrbitPoint, float]] = []
        for ladder in BACKBONE_LADDERS:
            if any(p.floquet is not None and p.floquet.stable for p, _ in seeds):
                break
            seeds += self._backbone_seeds(omega_s, ladder, seeds, first_stable, form)
        return seeds

    def _backbone_seeds(self, omega_s: float, ladder: Sequence[float],
                        known: Sequence[tuple[OrbitPoint, float]] = (),
                        first_stable: bool = False, form: str = "rest"
                        ) -> list[tuple[OrbitPoint, float]]:
        """The distinct orbits at the fixed shedding frequency omega_s reached from the
        backbone guesses: for each amplitude A = B / |F| of ``ladder``, the guess of
        :func:`lock_in.lock_in_orbit_guess` at the response frequency of
        :func:`lock_in.lock_in_response_frequency`, in the guess form ``form``
        (:func:`lock_in.guess_in_form`), corrected by Newton
        at fixed omega_s (amplitude free). Kept: converged, lock-in amplitude above 1e-6
        (not the trivial state) and not within 1e-6 relative of an orbit already kept (or
        of ``known``). Stable ones first; with the seed amplitude A. ``first_stable``: the
        ladder stops at the first stable orbit kept."""
        problem, F = self.problem, self.problem.model.params.F
        if F == 0:
            return []
        omega_d = lock_in_damped_frequency(problem.model.params, omega_s)
        found: list[tuple[OrbitPoint, float]] = []
        for forcing in ladder:
            amplitude = forcing / abs(F)
            omega, wake = lock_in_response_frequency(problem, omega_s, amplitude, omega_d)
            z = None if omega is None else lock_in_orbit_guess(problem, omega_s, amplitude,
                                                                omega, wake)
            if z is not None:
                z = guess_in_form(problem, z, omega_s, form)
            if z is None:
                continue
            z, ok, _ = problem.correct_fixed(z, omega_s, BACKBONE_NEWTON_ITERATIONS,
                                             abandon=self._seed_abandon((*known, *found)))
            if not ok or not np.all(np.isfinite(z)):
                continue
            amp = problem.observables(z, omega_s, span=False).amplitude
            if amp <= 1e-6 or any(abs(p.observables.amplitude - amp) <= 1e-6 * amp
                                  for p, _ in (*known, *found)):
                continue
            found.append((problem.make_point(np.concatenate([z, [omega_s]])), amplitude))
            fl = found[-1][0].floquet
            if first_stable and fl is not None and fl.stable:
                break
        return sorted(found, key=lambda s: not (s[0].floquet is not None
                                                and s[0].floquet.stable))

    def _seed_abandon(self, found: Sequence[tuple[OrbitPoint, float]]):
        """The backbone seeds' Newton stop (:meth:`PeriodicOrbitProblem.correct_fixed`): an
        update larger than SEED_DIVERGED times the iterate (weighted Fourier norm) is a
        diverging start (measured on the Aster 570 envelope: such starts never come back
        within BACKBONE_NEWTON_ITERATIONS); an iterate within SEED_DUPLICATE of an orbit
        already found, with an update below that, converges to it (Newton's quadratic
        convergence), and would be dropped as a duplicate."""
        problem = self.problem
        known = [p.z for p, _ in found]
        sizes = [problem.orbit_norm(z) for z in known]

        def abandon(z: np.ndarray, dz: np.ndarray) -> bool:
            size, step = problem.orbit_norm(z), problem.orbit_norm(dz)
            if not np.isfinite(step) or step > SEED_DIVERGED * size:
                return True
            return step <= SEED_DUPLICATE * size and any(
                problem.orbit_norm(z - k) <= SEED_DUPLICATE * s
                for k, s in zip(known, sizes, strict=True))

        return abandon

    def _harmonic_balance_seeds(self, omega_s: float) -> list[tuple[OrbitPoint, float]]:
        """Orbits near omega_s on the amplitude ladder SEED_FORCING (A = B/|F|), each
        corrected from :func:`lock_in.lock_in_orbit_guess` with its amplitude fixed and
        omega_s free, kept when in the search window; stable ones first."""
        problem, F = self.problem, self.problem.model.params.F
        seeds = []
        for forcing in SEED_FORCING if F != 0 else ():
            z = lock_in_orbit_guess(problem, omega_s, forcing / abs(F))
            if z is None:
                continue
            u, ok = problem.correct_fixed_amplitude(z, omega_s, self.amp_index,
                                                    z[self.amp_index])
            if ok and self.window[0] <= u[-1] <= self.window[1]:
                seeds.append((problem.make_point(u), forcing))
        return sorted(seeds, key=lambda s: not (s[0].floquet is not None
                                                and s[0].floquet.stable))

    def _trace_both_ways(self, point: OrbitPoint, record: StartRecord, info: dict) -> None:
        """The branch through ``point``, traced both ways in omega_s, kept with ``record``."""
        direction = np.zeros(self.problem.n)
        direction[-1] = 1.0
        kw = dict(branch_id=len(self.branches), start_info=info, progress=self.progress,
                  job_start=self.job_start)
        fwd, back = trace_two_sided(
            lambda d, counted: trace_branch(self.problem, point, d, self.range,
                                            counted=counted, **kw)[0], direction)
        self._keep(join_two_sided(fwd, back), record, check_duplicate=False)

    def _carried_starts(self, omega_s: float) -> None:
        """Starts from the orbits of another basis (``seeds``: the one-mode probe's orbit
        that centred the window, or the first pass's stable orbits for a widened window),
        in turn until one traces a stable lock-in branch: the guess of
        :func:`lock_in.seed_guess` corrected at omega_s (BACKBONE_NEWTON_ITERATIONS);
        traced both ways when it converges to a stable orbit that no branch holds yet. They
        are tried where the seeds traced no stable orbit, before a time integration. A
        seed that converges to no new stable orbit is recorded as such (not a failure)."""
        problem = self.problem
        for n, seed in enumerate(self.seeds):
            detail = {"seed": "carried", "seed_index": n, "seed_omega_s": seed.omega_s,
                      "seed_omega": seed.omega}
            z = seed_guess(problem, seed, omega_s)
            ok = False
            if z is not None:
                z, ok, _ = problem.correct_fixed(z, omega_s, BACKBONE_NEWTON_ITERATIONS)
                ok = ok and bool(np.all(np.isfinite(z)))
            point = problem.make_point(np.concatenate([z, [omega_s]])) if ok else None
            if point is None or point.observables.amplitude <= 1e-6:
                why = "its guess did not converge" if point is None else "converged to rest"
            elif point.floquet is None or not point.floquet.stable:
                why = "converged to an unstable orbit"
            elif _on_existing_branch(problem, self.branches, point):
                self.starts.append(StartRecord("lock_in", omega_s, StartStatus.DUPLICATE,
                                               "lies on a branch already traced",
                                               detail=detail))
                continue
            else:
                self._trace_both_ways(point, StartRecord("lock_in", omega_s,
                                                         StartStatus.TRACED, detail=detail),
                                      {"kind": "lock_in", "omega_s": omega_s,
                                       "seed": "carried"})
                if self._has_stable_lock_in():
                    return
                continue
            self.starts.append(StartRecord("lock_in", omega_s,
                                           StartStatus.NO_NEW_STABLE_ORBIT,
                                           f"carried seed: {why}", detail=detail))

    def _time_integration_start(self, omega_s: float, kind: str = "time_integration") -> None:
        point, info = orbit_from_time_integration(self.problem, omega_s)
        info["kind"] = kind
        detail = {"stages": info["stages"]}
        if point is None:
            self.starts.append(StartRecord(kind, omega_s, StartStatus.FAILED,
                                           f"{info['status']}: {info['reason']}",
                                           detail=detail))
            return
        if _on_existing_branch(self.problem, self.branches, point):
            self.starts.append(StartRecord(kind, omega_s, StartStatus.DUPLICATE,
                                           "lies on a branch already traced", detail=detail))
            return
        self._trace_both_ways(point, StartRecord(kind, omega_s, StartStatus.TRACED,
                                                 detail=detail), info)
