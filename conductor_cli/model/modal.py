"""Linear modal analysis: natural frequencies of the conductor with its dampers.

The undamped, unforced linearisation of the Galerkin model (see :mod:`conductor_cli.model.equations`
and docs/model.md) about the trivial state, with the wake variable left out::

    M_ww w'' + diag(K_i) w + 2 S^T k (S w - v) = 0        (beam rows, as in the model)
    alpha_2 v'' - k (S w - v)                = 0        (damper rows)

The model's beam rows carry the factor 2 of the Galerkin projection (int sin^2 = 1/2), so
halving them makes the problem symmetric::

    M_s = [[M_ww/2, 0], [0, diag(alpha_2)]]
    K_s = [[diag(K_i)/2 + S^T diag(k) S, -S^T diag(k)], [-diag(k) S, diag(k)]]

Both are symmetric positive definite (the potential energy is
``sum K_i w_i^2/4 + sum k_p (S_p.w - v_p)^2/2``). The point attachment makes the stiffness
entries grow like (N pi)^4 while the frequencies of interest stay small, so the pencil is
solved inverted, ``M_s x = (1/omega^2) K_s x``: the low frequencies are then the *largest*
eigenvalues and keep full relative accuracy for any N (the direct form ``K_s x = omega^2 M_s x``
loses about eps*(N pi)^4/omega_1^2 relative accuracy, ~1e-5 at N = 4000).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.linalg as sl

from conductor_cli.model.equations import ConductorModel
from conductor_cli.model.params import ModelParams, ParameterError

#: The paper's Table 1 (Hz) for its single-damper validation case (see ``table1_params``).
TABLE1_PAPER = {
    "present": (2.3950, 2.6677, 4.7941, 7.2143, 9.6343),
    "multiple_scales": (2.3634, 2.6366, 4.8244, 7.2402, 9.6696),
    "fea": (2.3845, 2.6387, 4.8164, 7.2337, 9.6663),
}


def bare_beam_frequencies(s: float, modes: int | np.ndarray) -> np.ndarray:
    """Nondimensional natural frequencies of the pinned tensioned beam (no dampers).

    ``omega_j = j*pi*sqrt(j**2*pi**2 + 2*s**2)`` for ``j = 1..modes`` (or the given j's).
    """
    j = np.arange(1, int(modes) + 1) if np.ndim(modes) == 0 else np.asarray(modes, float)
    return j * np.pi * np.sqrt(j**2 * np.pi**2 + 2.0 * float(s) ** 2)


@dataclass(frozen=True)
class ModalResult:
    """Natural frequencies (ascending) and mass-normalised mode shapes.

    omega         nondimensional angular frequencies, shape (count,)
    frequency_hz  omega / (2*pi*time_scale)
    shapes        (N + n, count): columns are modes over [w_1..w_N, v_1..v_n], normalised so
                  that shape.T @ M_s @ shape = I, sign fixed so the largest entry is positive
    beam_modes    N, the number of Galerkin beam modes used
    mode_numbers  their sine-mode numbers (1..N or the chosen window)
    n_dampers     n
    time_scale    seconds per unit nondimensional time
    damper_fraction  share of each mode's kinetic energy in the suspended damper masses
    """

    omega: np.ndarray
    frequency_hz: np.ndarray
    shapes: np.ndarray
    beam_modes: int
    n_dampers: int
    time_scale: float
    damper_fraction: np.ndarray
    mode_numbers: tuple[int, ...] | None = None  # sine-mode numbers (None: 1..beam_modes)

    def __len__(self) -> int:
        return len(self.omega)

    def table(self) -> pd.DataFrame:
        """One row per mode: mode, omega, frequency_hz, damper_fraction, dominant."""
        frac = self.damper_fraction
        N = self.beam_modes
        dominant = []
        for c in range(len(self)):
            shape = np.abs(self.shapes[:, c])
            if frac[c] > 0.5:
                p = int(np.argmax(shape[N:])) + 1
                dominant.append(f"damper {p}")
            else:
                numbers = self.mode_numbers or tuple(range(1, N + 1))
                k = int(np.argmax(shape[:N]))
                dominant.append(f"beam {numbers[k]}" if k < len(numbers)
                                else f"residual {k - len(numbers) + 1}")
        return pd.DataFrame(
            {
                "mode": np.arange(1, len(self) + 1),
                "omega": self.omega,
                "frequency_hz": self.frequency_hz,
                "damper_fraction": frac,
                "dominant": dominant,
            }
        )


def linear_matrices(params: ModelParams) -> tuple[np.ndarray, np.ndarray]:
    """The symmetric mass and stiffness matrices (M_s, K_s) over [w_1..w_N, v_1..v_n]."""
    model = ConductorModel(params)
    N, n = model.N, model.n
    S, k = model.S, model.k
    M = np.zeros((N + n, N + n))
    K = np.zeros_like(M)
    M[:N, :N] = 0.5 * model.mass_ww
    M[N:, N:] = np.diag(model.alpha_2)
    K[:N, :N] = np.diag(0.5 * model.modal_stiffness) + (S.T * k) @ S
    K[:N, N:] = -(S.T * k)
    K[N:, :N] = -(S.T * k).T
    K[N:, N:] = np.diag(k)
    return M, K


def natural_frequencies(
    params: ModelParams, modes: int | None = None, count: int | None = None
) -> ModalResult:
    """Natural frequencies of the linearised conductor + dampers.

    ``modes`` overrides ``params.beam_modes`` (the number N of sine modes, without residual
    modes); ``count`` limits
    the result to the lowest ``count`` frequencies (default: all N + n).
    """
    if modes is not None:
        if isinstance(modes, bool) or not isinstance(modes, (int, np.integer)) or modes < 1:
            raise ParameterError("beam_modes", f"must be an integer >= 1, got {modes!r}")
        params = params.with_values(beam_modes=int(modes), residual_modes=False,
                                    lock_in_mode=min(params.lock_in_mode, int(modes)))
    M, K = linear_matrices(params)
    dim = M.shape[0]
    count = dim if count is None else max(1, min(int(count), dim))
    mu, vecs = sl.eigh(M, K, subset_by_index=[dim - count, dim - 1])
    order = np.argsort(mu)[::-1]  # largest 1/omega^2 first = lowest frequency first
    mu, vecs = mu[order], vecs[:, order]
    omega = 1.0 / np.sqrt(mu)
    # eigh normalises vecs.T K vecs = I; rescale to vecs.T M vecs = I
    vecs = vecs * omega[None, :]
    big = np.argmax(np.abs(vecs), axis=0)
    vecs = vecs * np.sign(vecs[big, np.arange(count)])[None, :]
    N = params.n_beam_modes
    share = np.einsum("ic,ij,jc->c", vecs[N:], M[N:, N:], vecs[N:])
    return ModalResult(
        omega=omega,
        frequency_hz=omega / (2.0 * np.pi * params.time_scale),
        shapes=vecs,
        beam_modes=N,
        n_dampers=params.n_dampers,
        time_scale=params.time_scale,
        damper_fraction=np.clip(share, 0.0, 1.0),
        mode_numbers=params.mode_numbers,
    )


__all__ = [
    "TABLE1_PAPER",
    "ModalResult",
    "bare_beam_frequencies",
    "linear_matrices",
    "natural_frequencies",
]
