"""Where to start the lock-in family by time integration, from the linearised structure.

On a real span (a high lock-in mode, a weak wake coupling, a conductor self-damping term) the
stable lock-in family need not be connected to a Hopf point of the trivial state in the
range: the trivial state can stay stable (or lose stability through a small "wake" orbit),
and the large locked orbit lives on a separate, isola-like family that a Hopf start never
reaches (issue 12, item 6). Vortex-induced vibration locks in where the shedding frequency
meets the structure's own frequency, so the starts are chosen there:

    omega_s* = omega_d(omega_s*),

omega_d(omega_s) the damped natural frequency of the lock-in mode of the structure (beam and
dampers, the wake rows and columns removed; it includes the aerodynamic damping
f_L 2 alpha / omega_s, which changes with omega_s: :func:`families.lock_in_damped_frequency`),
solved by fixed-point iteration from the undamped natural frequency (the map is a
contraction: d omega_d / d omega_s is of the order of the aerodynamic damping ratio, << 1).
The starts are omega_s* (1 + m) for the margins m of :data:`LOCK_IN_MARGINS` (nearest first):
the locked orbit of the Van der Pol wake exists over a band of detuning around omega_s*
whose width grows with the coupling, so one start at the coincidence and a few at a percent
or so on either side cover it. All quantities are nondimensional (omega_s = 2 pi f_s t_s).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from conductor_cli.model.params import ModelParams

#: relative offsets of the starts from the coincidence omega_s*, tried in this order
LOCK_IN_MARGINS = (0.0, 0.01, -0.01, 0.03, -0.03)
#: fixed-point iterations and relative tolerance of omega_s* = omega_d(omega_s*)
COINCIDENCE_ITERATIONS = 20
COINCIDENCE_RTOL = 1e-10


def lock_in_coincidence(params: ModelParams) -> float:
    """omega_s* with omega_s* = omega_d(omega_s*) (nondimensional): the shedding frequency
    that equals the damped natural frequency of the lock-in mode. Fixed-point iteration from
    the undamped natural frequency omega_n,j; returns the last iterate after
    COINCIDENCE_ITERATIONS (the residual is then at the level of the contraction factor to
    that power, far below the margins)."""
    from conductor_cli.engine.families import (
        lock_in_damped_frequency,
        lock_in_natural_frequency,
    )

    omega_s = lock_in_natural_frequency(params)
    for _ in range(COINCIDENCE_ITERATIONS):
        new = lock_in_damped_frequency(params, omega_s)
        if abs(new - omega_s) <= COINCIDENCE_RTOL * omega_s:
            return new
        omega_s = new
    return omega_s


def lock_in_starts(
    params: ModelParams,
    omega_s_range: tuple[float, float],
    margins: Sequence[float] = LOCK_IN_MARGINS,
    search_window: tuple[float, float] | None = None,
) -> tuple[float, ...]:
    """Time-integration starts for the lock-in family: omega_s* (1 + m) for m in ``margins``
    (in that order) that lie in ``omega_s_range``; when none does but omega_s* lies in
    ``search_window`` (the families' window around the range), the range end nearest to
    omega_s* (the family may reach into the range from outside). Empty when omega_s* is
    beyond the window. Nondimensional omega_s."""
    lo, hi = omega_s_range
    star = lock_in_coincidence(params)
    starts: list[float] = []
    for m in margins:
        ws = star * (1.0 + m)
        if lo <= ws <= hi and all(abs(ws - s) > 1e-12 * ws for s in starts):
            starts.append(ws)
    if not starts and search_window is not None and search_window[0] <= star <= search_window[1]:
        starts.append(lo if star < lo else hi)
    return tuple(starts)


#: wake forcing amplitudes B = |F| A of the harmonic-balance seeds (A the lock-in modal
#: amplitude, F the wake coupling group): the locked wake response is nonlinear in B, and the
#: lock-in orbits of the paper's (B ~ 1) and of a calibrated real conductor (B = |F_D| y/D,
#: 3-45 over 0.05 <= y/D <= 0.8) both lie in this ladder
SEED_FORCING = (1.0, 3.0, 10.0, 30.0)


@functools.lru_cache(maxsize=8)
def _wake_harmonic_balance(harmonics: int):
    """The wake equation's harmonic balance with ``harmonics`` harmonics (one per process:
    its matrices depend on H alone and are only read)."""
    from conductor_cli.model.wake_power import WakeHarmonicBalance

    whb = WakeHarmonicBalance(harmonics)
    for a in (whb.theta, whb.E, whb.Ed, whb.Edd, whb.P, whb.cos1):
        a.flags.writeable = False
    return whb


@functools.lru_cache(maxsize=1024)
def _wake_branch(harmonics: int, G: float, C_L0: float, B: float):
    """The wake's locked-response branch of forcing B on its fixed tuning grid
    (:class:`wake_power.WakeBranch`), one per process: every job's backbone ladder asks for
    the same forcings at nearby tunings, and its responses depend on the key alone (so a
    job's result does not depend on the jobs before it in the process)."""
    from conductor_cli.model.wake_power import WakeBranch

    return WakeBranch(_wake_harmonic_balance(harmonics), G, C_L0, B)


def _locked_wake(problem, nu: float, amplitude: float, guess=None):
    """The locked periodic response of the wake equation to the lock-in mode's motion
    w_j = A sin(theta) at tuning nu = omega_s / omega (module wake_power; None when it does
    not converge): q'' - nu G (C_L0^2 - 3 q^2) q' + nu^2 q = nu F A cos(theta) (d/dtheta).
    From ``guess`` (a response at the same A and a tuning less than NU_STEP away) by one
    Newton solve, else from the forcing's branch on its fixed tuning grid
    (:func:`_wake_branch`: one solve from the grid point before nu, instead of steps of
    NU_STEP from a guess farther away). Returns (the response, its harmonic-balance
    object)."""
    from conductor_cli.model.wake_power import NU_STEP, WakeCoefficients

    p = problem.model.params
    H = max(problem.hb.harmonics, 5)
    whb = _wake_harmonic_balance(H)
    # the reduced form takes B = F_D eta: with eta = 1, F_D = F A is the forcing itself
    coeffs = WakeCoefficients(C_L0=p.C_L0, G=p.G, F_D=p.F * amplitude)
    if guess is not None and abs(nu - guess.nu) < NU_STEP:
        resp = whb.solve_at_nu(nu, coeffs.G, coeffs.C_L0, coeffs.F_D, guess)
    else:
        resp = _wake_branch(H, float(p.G), float(p.C_L0), float(coeffs.F_D)).at(nu)
    return (resp if resp.converged else None), whb


def lock_in_orbit_guess(problem, omega_s: float, amplitude: float,
                        omega: float | None = None, wake=None):
    """A harmonic-balance guess z = [vec(C), omega] of a lock-in orbit at the shedding
    frequency omega_s with lock-in modal amplitude A = ``amplitude`` (nondimensional) and
    response frequency ``omega`` (default omega_s):

        w_j = A sin(theta), the other beam modes at rest, each suspended mass in its linear
        response to the clamp motion S_pj w_j (below) at frequency omega, and q(theta) the
        locked periodic response of the wake equation at tuning nu = omega_s / omega,
        q'' - nu G (C_L0^2 - 3 q^2) q' + nu^2 q = nu F A cos(theta) (d/dtheta; the model's
        wake row for that motion, solved by harmonic balance: model/wake_power.py).

    ``wake``: a wake response at amplitude A and a nearby tuning to continue from. None
    when the wake response does not converge."""
    omega = float(omega_s if omega is None else omega)
    model, hb = problem.model, problem.hb
    resp, whb = _locked_wake(problem, omega_s / omega, amplitude, wake)
    if resp is None:
        return None
    theta = 2.0 * np.pi * np.arange(hb.n_samples) / hb.n_samples
    h = np.arange(1, whb.H + 1)
    c = resp.coefficients
    q = c[0] + np.cos(np.outer(theta, h)) @ c[1:whb.H + 1] \
        + np.sin(np.outer(theta, h)) @ c[whb.H + 1:]
    dq = np.cos(np.outer(theta, h)) @ (h * c[whb.H + 1:]) \
        - np.sin(np.outer(theta, h)) @ (h * c[1:whb.H + 1])
    X = np.zeros((model.n_states, theta.size))
    j, d = model.j, model.d
    X[j] = amplitude * np.sin(theta)
    X[d + j] = amplitude * omega * np.cos(theta)
    # suspended masses: the linear response to the clamp motion u_p = S_pj A sin(theta),
    # v_p = Im(T_p S_pj A e^{i theta}), T_p = (k + i omega c_d) / (k - alpha_2 omega^2 +
    # i omega c_d) (the transmissibility of the damper's spring and dashpot, cubic term off)
    kc = model.k + 1j * omega * model.c_d
    trans = kc / (kc - model.alpha_2 * omega**2)
    clamp = (model.S[:, model.lock_in_index] * amplitude * trans)[:, None]
    phase = np.exp(1j * theta)[None, :]
    X[model.iv] = np.imag(clamp * phase)
    X[model.ivd] = np.imag(1j * omega * clamp * phase)
    X[model.iq] = q
    X[model.iqd] = omega * dq
    C = hb.fix_phase(hb.coefficients_from_samples(X))
    return hb.join(C, omega)


def with_linear_response(problem, z: np.ndarray, omega_s: float,
                         fixed: np.ndarray | None = None) -> np.ndarray | None:
    """The guess ``z`` = [vec(C), omega] with every state outside ``fixed`` (a boolean mask
    over the states; default the lock-in mode's w_j, w_j' and the wake's q, q') replaced by
    its linear response to the fixed ones: harmonic by harmonic, with the phasor
    Z_k = C_cos,k - i C_sin,k (x = Re(Z_k e^{ik theta})) and A = df/dx at rest (the rest
    Jacobian at omega_s, ``ConductorModel.trivial_jacobians``),

        (i k omega I - A_OO) Z_O,k = A_OF Z_F,k,        k = 1 .. H,

    F the fixed states, O the others (by default the other beam modes, the residual modes
    and the suspended masses), their means zero. With the default this is the guess of
    :func:`lock_in_orbit_guess` with the other beam modes in the response that the dampers
    and the in-span masses drive, instead of at rest: on a high mode the wake pulls the
    orbit's frequency onto a neighbour (module ``orbit_window``), which then moves as much
    as mode j itself (Aster 570, j = 176: mode 178 at 3.9 against 5.4 of mode 176). None
    when a system is singular or the response is not finite."""
    model, hb = problem.model, problem.hb
    C, omega = hb.split(z)
    C = np.array(C)
    A = model.trivial_jacobians([omega_s])[0]
    if fixed is None:
        fixed = np.zeros(model.n_states, dtype=bool)
        fixed[[model.j, model.d + model.j, model.iq, model.iqd]] = True
    free = ~fixed
    A_oo, A_of = A[np.ix_(free, free)], A[np.ix_(free, fixed)]
    eye = np.eye(A_oo.shape[0])
    C[free, 0] = 0.0
    for k in range(1, hb.harmonics + 1):
        Z_f = C[fixed, 2 * k - 1] - 1j * C[fixed, 2 * k]
        try:
            Z_o = np.linalg.solve(1j * k * omega * eye - A_oo, A_of @ Z_f)
        except np.linalg.LinAlgError:
            return None
        C[free, 2 * k - 1], C[free, 2 * k] = Z_o.real, -Z_o.imag
    return hb.join(C, omega) if np.all(np.isfinite(C)) else None


def with_node_partner(problem, z: np.ndarray, omega_s: float, partner: int
                      ) -> np.ndarray | None:
    """The guess ``z`` with the sine mode ``partner`` (a mode number of the basis, not j)
    moving with the lock-in mode, w_c = r w_j, r = -(S_c . S_j) / (S_c . S_c) (S_i the
    mode shapes at the dampers: the pair's motion at the dampers is zero, in least squares
    over the dampers), and every other state in its linear response to w_j, w_c and the
    wake (:func:`with_linear_response`). Near a clamp S_c ~ S_j and r ~ -1: two neighbours
    in anti-phase leave the damper still. None without that mode, when it has nodes at
    every damper (S_c = 0), or as :func:`with_linear_response`.

    Measured on the Aster 570 band with the damper at 0.5 m: modes 110, 112, 118 and 119
    have a stable orbit of this form (modes j and j + 1 at nearly equal amplitude, -0.99 of
    each other) that neither the guess with the other modes at rest nor in their linear
    response reaches; a time integration from rest settles on the same orbit (amplitude to
    1e-6) after 738-2193 cycles."""
    model, hb = problem.model, problem.hb
    modes = [int(m) for m in model.mode_numbers]
    if partner not in modes or partner == modes[model.j]:
        return None
    c, j = modes.index(partner), model.j
    S_c, S_j = model.S[:, c], model.S[:, j]
    norm = float(S_c @ S_c)
    if norm <= 1e-24 * float(S_j @ S_j):
        return None
    ratio = -float(S_c @ S_j) / norm
    C, omega = hb.split(z)
    C = np.array(C)
    C[c], C[model.d + c] = ratio * C[j], ratio * C[model.d + j]
    fixed = np.zeros(model.n_states, dtype=bool)
    fixed[[j, model.d + j, c, model.d + c, model.iq, model.iqd]] = True
    return with_linear_response(problem, hb.join(C, omega), omega_s, fixed)


@dataclass(frozen=True)
class LockInSeed:
    """A periodic orbit carried from one mode basis to another (nondimensional): its
    shedding frequency omega_s, response frequency omega, the sine modes it carries
    (``mode_numbers``, the lock-in mode among them; a sine mode has the same shape in every
    basis), the number of suspended masses, and the harmonic-balance coefficients
    (2 (m + n_dampers + 1), 2H + 1) of the carried states: the positions w_i (i in
    ``mode_numbers``), v_p, q, then their velocities in the same order. Residual modes are
    not carried (their shapes depend on the basis)."""

    omega_s: float
    omega: float
    mode_numbers: tuple[int, ...]
    n_dampers: int
    coefficients: np.ndarray

    def __post_init__(self):
        modes = tuple(int(m) for m in self.mode_numbers)
        object.__setattr__(self, "mode_numbers", modes)
        c = np.array(self.coefficients, dtype=float)
        rows = 2 * (len(modes) + self.n_dampers + 1)
        if (c.ndim != 2 or c.shape[0] != rows or c.shape[1] % 2 != 1
                or not np.all(np.isfinite(c))):
            raise ValueError(f"LockInSeed.coefficients: a finite ({rows}, 2H + 1) array")
        c.flags.writeable = False
        object.__setattr__(self, "coefficients", c)


def _carried_states(model, modes: Sequence[int], dampers: bool) -> list[int]:
    """The state indices, in :class:`LockInSeed` row order, of the sine modes ``modes``
    (all in the model), the suspended masses (when ``dampers``) and the wake: positions,
    then velocities."""
    index = {int(m): i for i, m in enumerate(model.mode_numbers)}
    positions = [index[m] for m in modes]
    positions += list(range(model.N, model.N + model.n)) if dampers else []
    positions.append(model.iq)
    return positions + [model.d + r for r in positions]


def lock_in_seed(problem, z: np.ndarray, omega_s: float) -> LockInSeed:
    """The :class:`LockInSeed` of the orbit z = [vec(C), omega] of ``problem`` at omega_s:
    every sine mode, suspended mass and the wake."""
    model = problem.model
    C, omega = problem.hb.split(z)
    modes = tuple(int(m) for m in model.mode_numbers)
    return LockInSeed(float(omega_s), float(omega), modes, model.n,
                      C[_carried_states(model, modes, True)])


def seed_guess(problem, seed: LockInSeed, omega_s: float) -> np.ndarray | None:
    """A guess z of ``problem`` at omega_s from ``seed``: the carried states both bases
    have (the shared sine modes, the suspended masses when their number agrees, the wake;
    the harmonics both have, the others zero), every other state in its linear response
    to them (:func:`with_linear_response`). None when the lock-in mode is not carried, or
    as that function."""
    model, hb = problem.model, problem.hb
    mine = {int(m) for m in model.mode_numbers}
    if int(model.mode_numbers[model.j]) not in seed.mode_numbers:
        return None
    dampers = seed.n_dampers == model.n
    m, n = len(seed.mode_numbers), seed.n_dampers
    shared = [a for a, mode in enumerate(seed.mode_numbers) if mode in mine]
    positions = shared + ([m + p for p in range(n)] if dampers else []) + [m + n]
    rows = positions + [m + n + 1 + r for r in positions]
    targets = _carried_states(model, [seed.mode_numbers[a] for a in shared], dampers)
    C = np.zeros((hb.n_states, hb.K))
    K = min(hb.K, seed.coefficients.shape[1])
    C[targets, :K] = seed.coefficients[rows, :K]
    fixed = np.zeros(model.n_states, dtype=bool)
    fixed[targets] = True
    return with_linear_response(problem, hb.join(C, seed.omega), omega_s, fixed)


#: lock-in modal amplitudes A of the backbone seeds: B = |F| A = 0.3 * 1.35^k, k = 0..19
#: (0.3 to 90; the ladder of SEED_FORCING, refined: a start converges from about a factor
#: of two around the orbit's amplitude, measured on the Aster 570 envelope modes)
#: the ladder shifted by these fractions of its step (in log B), tried in turn while the
#: ladders before gave no stable orbit: the orbits of a mode mixed with its neighbours have
#: narrow basins (Aster 570 envelope: j = 109 and 149 are reached from the midpoints only,
#: j = 146 and 147 from the quarter points only)
BACKBONE_LADDER_OFFSETS = (0.0, 0.5, 0.25, 0.75)
BACKBONE_LADDERS = tuple(tuple(0.3 * 1.35 ** (k + off) for k in range(20))
                         for off in BACKBONE_LADDER_OFFSETS)
BACKBONE_FORCING = BACKBONE_LADDERS[0]
#: the forms of a backbone guess: "rest" the other beam modes at rest
#: (:func:`lock_in_orbit_guess`; every start); at the coincidence, where "rest" gave no
#: stable orbit, before a time integration: "linear" the other modes in their linear
#: response (:func:`with_linear_response`), "node+1" and "node-1" mode j + 1 or j - 1
#: moving with mode j so that the dampers stand still (:func:`with_node_partner`). Aster
#: 570 band, 164 modes, every ladder at the coincidence: "rest" reached a stable orbit on
#: 136 modes at x_s = 1.465 m and 129 at 0.5 m, "linear" on 146 and 132, each on some the
#: other missed; together on 157 and 141
BACKBONE_GUESSES = ("rest", "linear", "node+1", "node-1")


def guess_in_form(problem, z: np.ndarray, omega_s: float, form: str) -> np.ndarray | None:
    """The backbone guess ``z`` of :func:`lock_in_orbit_guess` (the other modes at rest) in
    the guess form ``form`` of BACKBONE_GUESSES: unchanged ("rest"), with the other states
    in their linear response ("linear"), with mode j + 1 or j - 1 as node partner
    ("node+1", "node-1"). None as those functions."""
    if form == "rest":
        return z
    if form == "linear":
        return with_linear_response(problem, z, omega_s)
    if form in ("node+1", "node-1"):
        j = int(problem.model.mode_numbers[problem.model.j])
        return with_node_partner(problem, z, omega_s, j + (1 if form == "node+1" else -1))
    raise ValueError(f"unknown backbone guess form {form!r}; allowed: {BACKBONE_GUESSES}")


#: fixed-point iterations of the response frequency of a backbone seed
BACKBONE_ITERATIONS = 3
#: Newton iterations of a backbone seed's correction at fixed omega_s
BACKBONE_NEWTON_ITERATIONS = 15


def lock_in_response_frequency(problem, omega_s: float, amplitude: float,
                               omega_d: float):
    """The response frequency omega of a locked orbit with lock-in amplitude A at the
    shedding frequency omega_s, from the one-mode harmonic balance of the lock-in row
    (its sin(theta) part, the part in phase with w_j = A sin(theta)):

        M_jj (omega_d^2 - omega^2) A + (3/4) kappa A^3 - f_L q_s = 0,
        omega^2 = omega_d^2 + ((3/4) kappa A^2 - f_L q_s / A) / M_jj,

    kappa = (lambda / 4) (j pi)^4 the mid-plane stretching of mode j alone (the backbone of
    a hardening Duffing mode), M_jj the lock-in diagonal of the mass matrix, omega_d the
    lock-in mode's damped natural frequency (it carries the dampers' linear part), f_L the
    lift at omega_s and q_s the sin(theta) coefficient of the wake's locked response at
    tuning omega_s / omega. Fixed-point iteration (BACKBONE_ITERATIONS) from the backbone
    alone (q_s = 0). Nondimensional. Returns (omega, the wake response of the last
    iterate, to continue from), or (None, None) when a wake response does not converge."""
    model = problem.model
    p = model.params
    jpi4 = (model.mode_numbers[model.j] * np.pi) ** 4
    mass = model.mass_ww[model.j, model.j]
    cubic = 0.75 * 0.25 * p.lambda_ * jpi4 * amplitude**2
    f_L = model.lift(omega_s)[0]
    omega = float(np.sqrt(omega_d**2 + cubic / mass))
    resp = None
    for _ in range(BACKBONE_ITERATIONS):
        resp, whb = _locked_wake(problem, omega_s / omega, amplitude, resp)
        if resp is None:
            return None, None
        q_s = resp.coefficients[whb.H + 1]
        # floor: a quarter of omega_d^2 keeps the tuning finite for a strong softening lift
        omega = float(np.sqrt(max(omega_d**2 + (cubic - f_L * q_s / amplitude) / mass,
                                  0.25 * omega_d**2)))
    return omega, resp
