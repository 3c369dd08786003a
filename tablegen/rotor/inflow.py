"""Rotor inflow: Glauert momentum theory (seed App. D) and the Beddoes distribution (seed eq. 3.45).

Sign conventions (docs/frames.md): inflow ratios are positive *down* through the disc; alpha_TPP > 0
when the tip-path plane is tilted back relative to the flight path (the free stream then comes from
below and reduces the inflow).

References
----------
.. [1] Seed dissertation, Appendix D (eqs. D.8-D.23) and §3.3.2.2 (eq. 3.45).
.. [2] Johnson, W., *Helicopter Theory*, Princeton University Press, 1980, §4.1.
.. [3] Leishman, J. G., *Principles of Helicopter Aerodynamics*, 2nd ed., Cambridge University Press,
   2006, §2.14 and §3.4 (Beddoes' prescribed inflow, wake skew angle chi).
"""

from __future__ import annotations

import numpy as np

from tablegen.errors import ConvergenceError, InputRangeError

#: Default absolute tolerance on the D.14 residual.
INFLOW_TOL = 1e-13


def _residual(lam, mu, mu_tan, ct):
    s = np.sqrt(mu * mu + lam * lam)
    return lam + mu_tan - 0.5 * ct / s, s


def glauert_inflow(mu, alpha_tpp, ct, *, tol: float = INFLOW_TOL, max_iter: int = 60, guess=None):
    """Total inflow ratio through the tip-path plane from Glauert's momentum theory, seed eq. (D.14).

    Solves ``lambda = C_T / (2 sqrt(mu^2 + lambda^2)) - mu tan(alpha_TPP)`` for ``lambda``.

    The sign of the ``C_T`` term is re-derived: the OCR text of D.11/D.14 prints ``-C_T``, which
    contradicts D.8-D.9 (v_i = v_h^2 / sqrt(...), v_h > 0) and the seed's own positive-down convention
    for inflow (App. D.2); see docs/frames.md.

    The solver is a safeguarded Newton-Raphson iteration: a bracket ``[lo, hi]`` with
    ``f(lo) < 0 <= f(hi)`` is known in closed form (``lo = -mu tan(alpha)`` since the induced part is
    positive, ``hi = lambda_h + max(0, -mu tan(alpha))`` with ``lambda_h = sqrt(C_T/2)``), Newton steps
    that leave the bracket are replaced by bisection, so it converges for every state of the grid range,
    including hover (mu = 0) and steep descents. Starting from ``hi`` it finds the largest root, the
    normal working state where momentum theory has several roots (vortex-ring region).

    Parameters
    ----------
    mu : array_like
        Advance ratio V cos(alpha_TPP) / (Omega R) [-], eq. (D.12); 0 <= mu.
    alpha_tpp : array_like
        Tip-path-plane angle of attack [rad], positive tilted back.
    ct : array_like
        Thrust coefficient T / (rho A (Omega R)^2) [-], eq. (D.13); C_T > 0.
    tol : float
        Absolute tolerance on the residual of D.14 [-].
    max_iter : int
        Iteration limit; :class:`~tablegen.errors.ConvergenceError` if it is reached.
    guess : array_like, optional
        Starting value (e.g. the previous time step); clipped into the bracket. By default the
        alpha = 0 solution (D.21) shifted by ``-mu tan(alpha)``.

    Returns
    -------
    numpy.ndarray
        lambda_TPP [-], positive down.
    """
    mu, alpha, ct = np.broadcast_arrays(
        np.asarray(mu, dtype=float), np.asarray(alpha_tpp, dtype=float), np.asarray(ct, dtype=float)
    )
    shape = mu.shape
    mu, alpha, ct = (np.ravel(a) for a in (mu, alpha, ct))
    if np.any(~np.isfinite(mu)) or np.any(mu < 0):
        raise InputRangeError(f"mu: {_rng(mu)} must be finite and >= 0")
    if np.any(~np.isfinite(alpha)) or np.any(np.abs(alpha) >= np.pi / 2):
        raise InputRangeError(f"alpha_tpp: {_rng(np.degrees(alpha))} deg must be finite and within +-90 deg")
    if np.any(~np.isfinite(ct)) or np.any(ct <= 0):
        raise InputRangeError(f"ct: {_rng(ct)} must be finite and > 0")
    mu_tan = mu * np.tan(alpha)
    if guess is None:
        # induced inflow of the alpha = 0 state (D.21) shifted by the free-stream term: close to the
        # root over the grid range, so plain Newton needs 3-4 steps.
        lam = np.sqrt(0.5 * (np.sqrt(mu**4 + ct * ct) - mu * mu)) - mu_tan
    else:
        lam = np.array(np.broadcast_to(np.asarray(guess, float), shape), dtype=float).ravel()
    # fast path: unguarded Newton steps on the whole array ...
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(4):
            s2 = mu * mu + lam * lam
            s = np.sqrt(s2)
            lam = lam - (lam + mu_tan - 0.5 * ct / s) / (1.0 + 0.5 * ct * lam / (s2 * s))
        f, _ = _residual(lam, mu, mu_tan, ct)
        lo = -mu_tan
        ok = (np.abs(f) <= tol) & (lam >= lo)
    if np.all(ok):
        return lam.reshape(shape)
    # ... and the safeguarded iteration for the few that did not converge (or found a lower root).
    bad = ~ok
    lam[bad] = _safeguarded(mu[bad], mu_tan[bad], ct[bad], alpha[bad], tol, max_iter)
    return lam.reshape(shape)


def _safeguarded(mu, mu_tan, ct, alpha, tol, max_iter):
    lo = -mu_tan.copy()
    hi = np.sqrt(0.5 * ct) + np.maximum(0.0, -mu_tan)
    lam = hi.copy()
    for _ in range(max_iter):
        f, s = _residual(lam, mu, mu_tan, ct)
        done = np.abs(f) <= tol
        if np.all(done):
            return lam
        neg = f < 0
        lo = np.where(neg, lam, lo)
        hi = np.where(neg, hi, lam)
        df = 1.0 + 0.5 * ct * lam / (s * s * s)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = lam - f / df
        bad = ~np.isfinite(step) | (step <= lo) | (step >= hi)
        lam = np.where(done, lam, np.where(bad, 0.5 * (lo + hi), step))
    f, _ = _residual(lam, mu, mu_tan, ct)
    worst = int(np.argmax(np.abs(f)))
    if np.abs(f[worst]) > tol:
        raise ConvergenceError(
            f"Glauert inflow (eq. D.14) did not converge in {max_iter} iterations at mu="
            f"{mu[worst]:g}, alpha_tpp={np.degrees(alpha[worst]):g} deg, "
            f"ct={ct[worst]:g}: residual {abs(f[worst]):.2e} > {tol:.1e}"
        )
    return lam


def induced_inflow(lambda_tpp, mu, alpha_tpp):
    """Induced inflow ratio lambda_i = lambda_TPP + mu tan(alpha_TPP) [-], seed eq. (D.16)."""
    return np.asarray(lambda_tpp) + np.asarray(mu) * np.tan(alpha_tpp)


def hub_plane_inflow(lambda_tpp, mu, a1):
    """Inflow ratio through the hub plane lambda_HP = lambda_TPP + mu a1 [-], seed eq. (D.18).

    The seed's eq. (3.15) prints a minus sign, contradicting D.16-D.18; D.18 is used (docs/frames.md).
    """
    return np.asarray(lambda_tpp) + np.asarray(mu) * np.asarray(a1)


def taylor_inflow(mu, alpha_tpp, ct, ct0, *, alpha0: float = 0.0):
    """First-order Taylor expansion of lambda_TPP about (C_T0, alpha_TPP0 = 0), seed eqs. (D.20)-(D.23).

    The base point uses the closed-form solution at alpha = 0 (D.21):
    ``lambda_0 = sqrt((-mu^2 + sqrt(mu^4 + C_T0^2)) / 2)``. The derivatives are the exact implicit
    derivatives of D.14 at that point,

    ``d lambda / d C_T = 1 / (2 s (1 + C_T0 lambda_0 / (2 s^3)))``,
    ``d lambda / d alpha = -mu / (1 + C_T0 lambda_0 / (2 s^3))``, with ``s = sqrt(mu^2 + lambda_0^2)``.

    Re-derived: the OCR text of D.22-D.23 gives the explicit partial derivatives only (with the seed's
    sign of C_T), i.e. it omits the factor ``1 / (1 + C_T0 lambda_0 / (2 s^3))`` that accounts for
    lambda appearing on both sides of D.14; without it the expansion is not first-order exact.

    Parameters
    ----------
    mu : array_like
        Advance ratio [-].
    alpha_tpp : array_like
        TPP angle of attack [rad].
    ct : array_like
        Thrust coefficient [-].
    ct0 : array_like
        Nominal thrust coefficient of the expansion point [-].
    alpha0 : float
        Expansion angle [rad]; the seed uses 0.

    Returns
    -------
    numpy.ndarray
        Approximate lambda_TPP [-].
    """
    mu = np.asarray(mu, dtype=float)
    ct0 = np.asarray(ct0, dtype=float)
    if alpha0 == 0.0:
        lam0 = np.sqrt(0.5 * (-(mu**2) + np.sqrt(mu**4 + ct0**2)))  # D.21
    else:
        lam0 = glauert_inflow(mu, alpha0, ct0)
    s = np.sqrt(mu**2 + lam0**2)
    denom = 1.0 + 0.5 * ct0 * lam0 / s**3
    dl_dct = 0.5 / s / denom  # D.22 (implicit form)
    dl_da = -mu / np.cos(alpha0) ** 2 / denom  # D.23 (implicit form)
    return lam0 + dl_dct * (np.asarray(ct) - ct0) + dl_da * (np.asarray(alpha_tpp) - alpha0)


def wake_skew_angle(mu, lambda_tpp):
    """Wake skew angle chi = atan(mu / lambda_TPP) [rad], measured from the TPP normal (Leishman §3.4).

    ``atan2`` keeps chi in (0, pi) so that an up-flow (lambda < 0) gives a wake above the disc.
    """
    return np.arctan2(np.asarray(mu, dtype=float), np.asarray(lambda_tpp, dtype=float))


def beddoes_inflow(lambda_i0, lambda_tpp, mu, x_over_r, y_over_r):
    """Beddoes' prescribed induced-inflow distribution, seed eq. (3.45).

    ``lambda_i = lambda_i0 (1 + E x/R - E |y/R|^3)`` under the disc (x^2 + y^2 <= R^2) and
    ``lambda_i = 2 lambda_i0 (1 - E |y/R|^3)`` outside it (the fully developed wake downstream),
    with ``E = chi / 2`` (half the wake skew angle, Beddoes' empirical value).

    Parameters
    ----------
    lambda_i0 : array_like
        Mean induced inflow from momentum theory [-] (positive down).
    lambda_tpp : array_like
        Total inflow through the TPP [-], used for the wake skew angle.
    mu : array_like
        Advance ratio [-].
    x_over_r, y_over_r : array_like
        Position in the TPP frame divided by R (x aft, y starboard) [-].

    Returns
    -------
    numpy.ndarray
        Local induced inflow ratio [-] (positive down).
    """
    e = 0.5 * wake_skew_angle(mu, lambda_tpp)
    x = np.asarray(x_over_r, dtype=float)
    y3 = np.abs(np.asarray(y_over_r, dtype=float)) ** 3
    inside = x**2 + np.asarray(y_over_r, dtype=float) ** 2 <= 1.0
    li0 = np.asarray(lambda_i0, dtype=float)
    return np.where(inside, li0 * (1.0 + e * x - e * y3), 2.0 * li0 * (1.0 - e * y3))


def _rng(a) -> str:
    a = np.asarray(a, dtype=float)
    if a.size == 1:
        return f"{float(a.reshape(-1)[0]):g}"
    return f"values in [{np.nanmin(a):g}, {np.nanmax(a):g}] ({int(np.sum(~np.isfinite(a)))} non-finite)"
