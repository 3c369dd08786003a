"""Unsteady blade-section aerodynamics: Leishman-Beddoes incompressible indicial model (seed §3.3.3).

The circulatory lift of a 2-D section responds to a step in angle of attack with Wagner's function.
With R. T. Jones' two-term exponential approximation

.. math::  \\phi(s) = 1 - A_1 e^{-b_1 s} - A_2 e^{-b_2 s}

the Duhamel integral is evaluated by the one-step recursion of seed eqs. (3.48)-(3.50),

.. math::

    X(s) = X(s-\\Delta s)\\,e^{-b_1 \\Delta s} + A_1 \\Delta\\alpha_s,\\qquad
    Y(s) = Y(s-\\Delta s)\\,e^{-b_2 \\Delta s} + A_2 \\Delta\\alpha_s,\\qquad
    \\alpha_e = \\alpha - X - Y,

in the reduced time (semi-chords travelled) ``s = (2/c) int V dt`` (eq. 3.51). The seed's form is exact
for a step at a sample; Leishman's mid-point form (``A_i Delta alpha e^{-b_i Delta s / 2}``, second-order
for smooth inputs) is available as ``scheme="midpoint"``.

Indicial constants (R. T. Jones' approximation of the Wagner function, as used by Leishman [1], §8.14,
and by the seed, "the same values as used by Leishman in reference [36]"):

=====  ======  ==========================================
A1     0.165   amplitude of the slow term [-]
b1     0.0455  decay rate of the slow term [1/semichord]
A2     0.335   amplitude of the fast term [-]
b2     0.300   decay rate of the fast term [1/semichord]
=====  ======  ==========================================

Only the circulatory part is modelled (as in the seed); the non-circulatory (apparent-mass) lift is
omitted.

The high-frequency blade loads of a table point that use this model live in :mod:`tablegen.wake.loads`.

References
----------
.. [1] Leishman, J. G., *Principles of Helicopter Aerodynamics*, 2nd ed., Cambridge University Press,
       2006, §8.14 (indicial response, Wagner function, recurrence solution of Duhamel's integral).
.. [2] Jones, R. T., "The unsteady lift of a wing of finite aspect ratio", NACA Report 681, 1940.
.. [3] Wagner, H., "Über die Entstehung des dynamischen Auftriebes von Tragflügeln", ZAMM 5, 1925.
.. [4] Leishman, J. G., Beddoes, T. S., "A semi-empirical model for dynamic stall", J. American
       Helicopter Society 34(3), 1989.
"""

from __future__ import annotations

import numpy as np

from tablegen.errors import InputRangeError

#: R. T. Jones' Wagner-function constants (Leishman, PHA 2nd ed., §8.14; NACA Rep. 681).
JONES_A1 = 0.165
JONES_B1 = 0.0455
JONES_A2 = 0.335
JONES_B2 = 0.3


def wagner_jones(s, a1=JONES_A1, b1=JONES_B1, a2=JONES_A2, b2=JONES_B2):
    """Jones' exponential approximation of Wagner's indicial lift function [-] (Leishman PHA §8.14).

    Parameters
    ----------
    s : array_like
        Reduced time [semichords], s >= 0.
    """
    s = np.asarray(s, dtype=float)
    return 1.0 - a1 * np.exp(-b1 * s) - a2 * np.exp(-b2 * s)


def reduced_time_step(velocity, dt, chord):
    """Reduced-time increment Delta s = 2 V dt / c [semichords], seed eq. (3.51).

    Parameters
    ----------
    velocity : array_like
        Section speed normal to the span [m/s] (its magnitude is used, so reverse flow is allowed).
    dt : float or array_like
        Time step [s].
    chord : float
        Chord c [m].
    """
    if not chord > 0:
        raise InputRangeError(f"aero: chord = {chord}: expected > 0 m")
    return 2.0 * np.abs(np.asarray(velocity, dtype=float)) * np.asarray(dt, dtype=float) / chord


# 90 lines, 27 of them its docstring (each argument with its units): one recursion (seed eqs. 3.48-3.51), kept whole to
# read against the seed.
def indicial_effective_aoa(
    alpha,
    ds,
    *,
    a1=JONES_A1,
    b1=JONES_B1,
    a2=JONES_A2,
    b2=JONES_B2,
    scheme="seed",
    periodic=False,
    initial="steady",
):
    """Effective angle of attack from the indicial recursion, seed eqs. (3.48)-(3.50).

    Parameters
    ----------
    alpha : array_like, shape (n_time, ...)
        Quasi-steady angle of attack history [rad]; time along axis 0, any further axes are independent
        sections.
    ds : array_like, broadcastable to ``alpha``
        Reduced-time step from sample ``i-1`` to ``i`` [semichords] (eq. 3.51); ``ds[0]`` is used only
        in periodic mode (step from the last sample back to the first).
    a1, b1, a2, b2 : float
        Indicial constants (default: Jones, see the module docstring).
    scheme : {"seed", "midpoint"}
        ``seed``: eqs. (3.48)-(3.49) as printed; ``midpoint``: Leishman's ``A_i Delta alpha e^{-b_i ds/2}``.
    periodic : bool
        Treat the history as one period of a periodic signal (a steady rotor revolution): the deficiency
        states at the start are those of the periodic solution (solved exactly from the linear
        recursion), i.e. the response after infinitely many periods.
    initial : {"steady", "rest"}
        Non-periodic start: ``steady`` means ``alpha`` had been constant at ``alpha[0]`` for all earlier
        times (X = Y = 0); ``rest`` means it jumps from 0 to ``alpha[0]`` at the first sample.

    Returns
    -------
    ndarray, shape alpha.shape
        alpha_e [rad].
    """
    alpha = np.asarray(alpha, dtype=float)
    if alpha.ndim == 0 or alpha.shape[0] < 1:
        raise InputRangeError("aero: alpha must have a time axis (axis 0) of length >= 1")
    ds = np.broadcast_to(np.asarray(ds, dtype=float), alpha.shape)
    if np.any(ds < 0) or not np.all(np.isfinite(ds)):
        raise InputRangeError("aero: ds (reduced-time steps): expected finite values >= 0 semichords")
    if not np.all(np.isfinite(alpha)):
        raise InputRangeError("aero: alpha contains NaN or inf: expected finite angles [rad]")
    if scheme not in ("seed", "midpoint"):
        raise InputRangeError(f"aero: scheme = {scheme!r}: expected 'seed' or 'midpoint'")
    e1 = np.exp(-b1 * ds)
    e2 = np.exp(-b2 * ds)
    if scheme == "midpoint":
        g1 = a1 * np.exp(-0.5 * b1 * ds)
        g2 = a2 * np.exp(-0.5 * b2 * ds)
    else:
        g1 = np.full(ds.shape, a1)
        g2 = np.full(ds.shape, a2)
    n = alpha.shape[0]
    dalpha = np.empty_like(alpha)
    dalpha[1:] = alpha[1:] - alpha[:-1]
    x_state = np.zeros(alpha.shape[1:])
    y_state = np.zeros(alpha.shape[1:])
    out = np.empty_like(alpha)

    def one_pass(x, y, first_dalpha):
        dalpha[0] = first_dalpha
        for i in range(n):
            x = x * e1[i] + g1[i] * dalpha[i]
            y = y * e2[i] + g2[i] * dalpha[i]
            out[i] = alpha[i] - x - y
        return x, y

    if not periodic:
        if initial not in ("steady", "rest"):
            raise InputRangeError(f"aero: initial = {initial!r}: expected 'steady' or 'rest'")
        first = alpha[0] if initial == "rest" else np.zeros(alpha.shape[1:])
        one_pass(x_state, y_state, first)
        return out.copy()
    # The recursion is linear: a pass from X = Y = 0 ends at the particular states (x_p, y_p); the
    # periodic start X0 satisfies X0 = X0 * prod(e1) + x_p, solved exactly (no repeated periods needed).
    wrap = alpha[0] - alpha[-1]
    x_p, y_p = one_pass(x_state, y_state, wrap)
    p1 = np.prod(e1, axis=0)
    p2 = np.prod(e2, axis=0)
    if np.any(p1 >= 1.0) or np.any(p2 >= 1.0):
        raise InputRangeError(
            "aero: periodic indicial model needs a period of positive reduced time (ds > 0 somewhere)"
        )
    one_pass(x_p / (1.0 - p1), y_p / (1.0 - p2), wrap)
    return out.copy()
