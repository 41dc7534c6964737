"""Spring forces of the patch, vectorised: patent equations (1) and (2) of [0055].

Each spring pulls node i along the unit vector towards its terminal t (eq. 2) with the scalar force of
eq. (1). Taken literally, the damping term "- k_d [L(n) - L(n-1)] / dt" in the direction of eq. (2)
would push harder apart while the spring lengthens, which injects energy. We read it, as the project
does (firmware/core/spring_force.hpp explains the sign), as a damper opposing the change of length:

    F(n) = k_s [L(n) - L_R] + k_d [L(n) - L(n-1)] / dt        (positive: towards the terminal)

[0130] (second bullet) allows a force growing with a higher power of the extension; `power` > 1 selects
F = k_s e |e|^(p-1) for the elastic part. A spring of zero length has no direction: zero force, never NaN.
"""
from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.floating]


def spring_scalar(length: FloatArray, prev_length: FloatArray, ks: FloatArray, kd: FloatArray,
                  rest: FloatArray, dt: float, power: float = 1.0) -> FloatArray:
    """Eq. (1): scalar force, positive when the spring pulls the node towards its terminal."""
    e = length - rest
    elastic = ks * e if power == 1.0 else ks * e * np.abs(e) ** (power - 1.0)
    return elastic + kd * (length - prev_length) / dt


_TINY = {np.dtype(np.float64): float(np.finfo(np.float64).tiny), np.dtype(np.float32): float(np.finfo(np.float32).tiny)}


def spring_vectors(xi: FloatArray, xt: FloatArray, ks: FloatArray, kd: FloatArray, rest: FloatArray,
                   prev_length: FloatArray, dt: float, power: float = 1.0) -> tuple[FloatArray, FloatArray]:
    """Eq. (2) for many springs at once.

    xi, xt: (m, 3) node and terminal positions. Returns (force on xi (m, 3), current lengths (m,)).
    """
    d = xt - xi
    length = np.sqrt(np.einsum("ij,ij->i", d, d))
    f = spring_scalar(length, prev_length, ks, kd, rest, dt, power)
    # Below the smallest normal number the direction is meaningless (and 1/L may overflow): zero force.
    scale = np.zeros_like(length)
    np.divide(f, length, out=scale, where=length > _TINY[d.dtype])
    return d * scale[:, None], length
