"""Flapping of a two-bladed teetering rotor in longitudinal flight (seed §3.2.2.2 and App. F).

Three models of the first-harmonic flapping coefficients a1 (longitudinal, positive TPP tilted back)
and b1 (lateral, positive to starboard), eq. (3.2): ``beta = a0 - a1 cos(psi) - b1 sin(psi)``.

- second order, eqs. (3.16)-(3.17) = (F.9) for mu_y = p = 0;
- first order, flapping accelerations set to zero (seed eqs. 3.18-3.19, re-derived here from 3.16-3.17
  because the OCR text of those two equations is damaged): ``D xdot = f - K y`` solved for
  ``(a1dot, b1dot)``;
- quasi-steady, eqs. (3.40)-(3.41): rates and accelerations set to zero.

All functions are pure and vectorized; angles in radians, rates in rad/s.

Notation: ``gamma`` Lock number [-], ``omega`` rotor speed [rad/s], ``mu`` advance ratio relative to
the hub plane mu_x (eq. 3.14) [-], ``lam`` hub-plane inflow lambda_HP (positive down) [-], ``theta0``
collective [rad], ``A1``/``B1`` lateral/longitudinal cyclic [rad] (eq. 3.1), ``twist`` theta_TW [rad],
``a0`` coning (precone of a teetering rotor) [rad], ``q`` body pitch rate [rad/s].
"""

from __future__ import annotations


def flapping_forcing(a1, b1, mu, lam, theta0, A1, B1, twist, a0, q, gamma, omega):
    """Right-hand side ``f - K y`` of the flapping equation (F.9) for longitudinal flight [rad/s^2].

    Returns the two components (cosine and sine harmonic balance) that equal
    ``a1ddot + Omega (gamma/8 a1dot + 2 b1dot)`` and ``b1ddot - Omega (2 a1dot - gamma/8 b1dot)``.
    Seed eqs. (3.16)-(3.17) with the reduced matrices K and f of App. F.
    """
    w2 = omega * omega
    h = 1.0 + 0.5 * mu * mu
    r1 = w2 * (gamma / 6.0) * (mu * a0 - 0.75 * h * b1 + 0.75 * h * A1) - omega * (gamma / 8.0) * q
    r2 = 2.0 * omega * q + w2 * (gamma / 8.0) * (
        (1.0 - 0.5 * mu * mu) * a1
        - (8.0 / 3.0) * mu * theta0
        + (1.0 + 1.5 * mu * mu) * B1
        - 2.0 * mu * twist
        + 2.0 * mu * lam
    )
    return r1, r2


def flapping_second_order(a1, b1, a1dot, b1dot, mu, lam, theta0, A1, B1, twist, a0, q, gamma, omega):
    """Flapping accelerations (a1ddot, b1ddot) [rad/s^2], seed eqs. (3.16)-(3.17) / (3.29)-(3.30)."""
    r1, r2 = flapping_forcing(a1, b1, mu, lam, theta0, A1, B1, twist, a0, q, gamma, omega)
    a1ddot = -omega * (gamma / 8.0 * a1dot + 2.0 * b1dot) + r1
    b1ddot = omega * (2.0 * a1dot - gamma / 8.0 * b1dot) + r2
    return a1ddot, b1ddot


def flapping_first_order(a1, b1, mu, lam, theta0, A1, B1, twist, a0, q, gamma, omega):
    """Flapping rates (a1dot, b1dot) [rad/s] of the first-order model, seed eqs. (3.18)-(3.19).

    Re-derived (the OCR text of 3.18-3.19 / 3.32-3.34 / F.10-F.11 is damaged): with
    ``a1ddot = b1ddot = 0`` the second-order system (3.16)-(3.17) reads ``D (a1dot, b1dot) = r`` with
    ``D = Omega [[gamma/8, 2], [-2, gamma/8]]``, so

    ``a1dot = (8 gamma r1 - 128 r2) / (Omega (gamma^2 + 256))``,
    ``b1dot = (128 r1 + 8 gamma r2) / (Omega (gamma^2 + 256))``.

    Expanded, this is term by term the legible part of the seed's 3.18 (including the ``- q`` at its
    end) and of 3.19 (which has no q term: the q contributions of r1 and r2 cancel).
    """
    r1, r2 = flapping_forcing(a1, b1, mu, lam, theta0, A1, B1, twist, a0, q, gamma, omega)
    den = omega * (gamma * gamma + 256.0)
    return (8.0 * gamma * r1 - 128.0 * r2) / den, (128.0 * r1 + 8.0 * gamma * r2) / den


def flapping_quasi_steady(mu, lam, theta0, A1, B1, twist, a0, q, gamma, omega):
    """Quasi-steady flapping coefficients (a1, b1) [rad], seed eqs. (3.40)-(3.41) (= F.12-F.13).

    ``a1 = (8/3 mu theta0 + 2 mu theta_TW - (1 + 3/2 mu^2) B1 - 2 mu lambda_HP - 16/gamma q/Omega)
    / (1 - mu^2/2)``,
    ``b1 = (4/3 (mu a0 + 3/4 (1 + mu^2/2) A1) - q/Omega) / (1 + mu^2/2)``.
    With q = 0 these are the trim flapping equations (3.66)-(3.67).
    """
    qo = q / omega
    a1 = (
        (8.0 / 3.0) * mu * theta0 + 2.0 * mu * twist - (1.0 + 1.5 * mu * mu) * B1 - 2.0 * mu * lam
        - 16.0 / gamma * qo
    ) / (1.0 - 0.5 * mu * mu)
    h = 1.0 + 0.5 * mu * mu
    b1 = ((4.0 / 3.0) * (mu * a0 + 0.75 * h * A1) - qo) / h
    return a1, b1
