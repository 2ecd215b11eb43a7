"""Fixed-width (constant-thickness) pennation kinematics.

The fiber keeps a constant height h = ℓo sin αo, so ℓ^M sin α = h, ℓ^M_AT = ℓ^M cos α and
ℓ̇^M_AT = ℓ̇^M / cos α (reference ``calcFixedWidthPennatedFiberKinematics*.m``; paper Eqs 7,
37–40). A muscle whose optimal pennation angle is below √eps is treated as unpennated (α = 0),
as the reference does for the rabbit fibril.

References
----------
Millard, M., Franklin, D. W., & Herzog, W. (2023). eLife 12:RP88344, Eqs 7 and 37-40.
"""

from __future__ import annotations

import math

from numba import njit

SQRT_EPS = math.sqrt(2.220446049250313e-16)


def fixed_width_m(optimal_fiber_length_m: float, pennation_angle_rad: float) -> float:
    """Height h = ℓo sin αo [m] of the fixed-width fiber; 0 when αo ≤ √eps, which the reference
    treats as unpennated (the rabbit fibril)."""
    if pennation_angle_rad > SQRT_EPS:
        return float(optimal_fiber_length_m) * math.sin(pennation_angle_rad)
    return 0.0


@njit(cache=True)
def fiber_along_tendon(fiber_length_m, fixed_width_m):
    """Return (ℓ^M_AT [m], cos α, sin α) of a fiber of length ℓ^M [m] and height h [m].

    With h = 0 (unpennated) ℓ^M_AT = ℓ^M and α = 0. ℓ^M must exceed h; a shorter fiber is
    outside the model's domain and returns NaNs (the caller reports it).
    """
    if fixed_width_m <= 0.0:
        return fiber_length_m, 1.0, 0.0
    d = fiber_length_m * fiber_length_m - fixed_width_m * fixed_width_m
    if d <= 0.0:
        return math.nan, math.nan, math.nan
    lat = math.sqrt(d)
    return lat, lat / fiber_length_m, fixed_width_m / fiber_length_m


@njit(cache=True)
def fiber_from_along_tendon(fiber_length_along_tendon_m, fixed_width_m):
    """Return (ℓ^M [m], cos α, sin α) from the length along the tendon ℓ^M_AT [m].

    As in the reference a negative ℓ^M_AT loses its sign (ℓ^M = √(h² + ℓ_AT²)); cos α is then
    computed from the recovered ℓ^M.
    """
    lat = fiber_length_along_tendon_m
    if fixed_width_m <= 0.0:
        return abs(lat), 1.0, 0.0
    lce = math.sqrt(fixed_width_m * fixed_width_m + lat * lat)
    return lce, abs(lat) / lce, fixed_width_m / lce


@njit(cache=True)
def dalpha_dlce(fiber_length_m, cos_alpha, sin_alpha):
    """∂α/∂ℓ^M = −h / (ℓ^M² cos α) = −tan α / ℓ^M  [rad/m] (paper Eq. 39)."""
    if sin_alpha == 0.0:
        return 0.0
    return -sin_alpha / (cos_alpha * fiber_length_m)
