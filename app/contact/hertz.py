"""Hertz normal wheel-rail contact (DESIGN.md 2.4, reference-data.md section 4).

Geometry.  Near the contact point the gap between the undeformed surfaces is

    h(x, y) = A x^2 + B y^2,   A = (1/2)(1/R_wx + 1/R_rx),   B = (1/2)(1/R_wy + 1/R_ry)   (1/m)

with x the rolling direction, y lateral, R_wx the wheel rolling radius, R_rx = inf (straight rail),
R_wy the wheel transverse radius (inf for a conical tread; negative for a concave profile) and
R_ry the rail head transverse radius.  Radii are positive for convex surfaces.

Hertz solution (Kalker 1990 App. E; the same relations as eve70a/CONTACT ``m_hertz.f90``
``hzcalc3d``), for two bodies of the same elastic steel:

- g = b_min / a_maj <= 1 is the semi-axis ratio, k = sqrt(1 - g^2), K(k), E(k) the complete
  elliptic integrals.  g follows from the curvature ratio
      max(A, B) / min(A, B) = [E(k)/g^2 - K(k)] / [K(k) - E(k)].
- rho = 2/(A + B), E* = E / (2 (1 - nu^2)) (= G/(1 - nu)), c = sqrt(a b):
      c^3 = 3 F rho E(k) / (4 pi E* sqrt(g)),
      delta = 2 (c sqrt(g))^2 K(k) / (rho E(k))          (mutual approach, m)
  The semi-axis along the direction of smaller curvature is c/sqrt(g), along the larger c sqrt(g).
- Hence F = C_H delta^1.5 with
      C_H = (4 pi E*/3) sqrt(g)/(rho E(k)) * (rho E(k) / (2 g K(k)))^1.5       (N/m^1.5)
  and the peak pressure p0 = 3 F / (2 pi a b).

Normal force law: F_n = C_H max(delta, 0)^1.5 with the penetration
delta = (rail displacement) + (irregularity) - (wheel displacement) along the contact normal
(upward positive, see app/excitation/irregularities.py).  Loss of contact gives exactly F_n = 0.

The tangential (FASTSIM) part comes later; :class:`ContactPatch` already carries what it needs
(semi-axes, normal force, normal vector, force 3-vector).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk
from fe_import.errors import InputError
from fe_import.geometry import NOMINAL_WHEEL_RADIUS_M


class ContactParameterError(InputError):
    """Bad contact input (names the parameter, its value and the allowed range)."""


def _check_positive(name: str, value, allow_inf: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ContactParameterError(f"{name} = {value!r} is not a number") from None
    if math.isnan(v) or v <= 0.0 or (math.isinf(v) and not allow_inf):
        rng = "(0, inf]" if allow_inf else "(0, inf)"
        raise ContactParameterError(f"{name} = {value!r} is outside the allowed range {rng}")
    return v


def _curvature_ratio(g: float) -> float:
    """[E/g^2 - K]/[K - E] for semi-axis ratio g in (0, 1) (m = k^2 = 1 - g^2)."""
    m = 1.0 - g * g
    K = ellipk(m)
    E = ellipe(m)
    return (E / (g * g) - K) / (K - E)


def semi_axis_ratio(curvature_ratio: float) -> float:
    """Semi-axis ratio g = b_min/a_maj in (0, 1] for a curvature ratio max(A,B)/min(A,B) >= 1."""
    r = float(curvature_ratio)
    if not (r >= 1.0) or math.isinf(r):
        raise ContactParameterError(f"curvature ratio = {curvature_ratio!r} must be in [1, inf)")
    if r - 1.0 < 1e-10:
        return 1.0
    if r - 1.0 < 1e-5:
        # near-circular: the ratio formula loses digits to cancellation (K - E ~ pi m / 4); use its
        # expansion r - 1 = (3/2)(1 - g) + O((1 - g)^2), error O(1e-10) in g
        return 1.0 - (2.0 / 3.0) * (r - 1.0)
    # the ratio tends to 1 as g -> 1 and to infinity as g -> 0; it is monotone in between
    lo = 1e-6
    if _curvature_ratio(lo) < r:
        raise ContactParameterError(f"curvature ratio = {r} too large (semi-axis ratio below 1e-6)")
    return float(brentq(lambda g: _curvature_ratio(g) - r, lo, 1.0 - 1e-9, xtol=1e-15, rtol=1e-14))


@dataclass(frozen=True)
class ContactPatch:
    """Hertz contact ellipse at one contact for a given normal force.

    a_m: semi-axis in the rolling direction x (m); b_m: lateral semi-axis (m);
    normal_force_n: F_n (N, >= 0); approach_m: mutual approach delta (m);
    max_pressure_pa: p0 = 3 F/(2 pi a b) (Pa); normal_vector: unit normal (3,), pointing from the
    rail into the wheel (default +z), i.e. the force on the wheel is F_n * normal_vector.
    """

    a_m: float
    b_m: float
    normal_force_n: float
    approach_m: float
    max_pressure_pa: float
    normal_vector: tuple = (0.0, 0.0, 1.0)

    @property
    def length_m(self) -> float:
        """Patch length in the rolling direction, 2a (m)."""
        return 2.0 * self.a_m

    @property
    def force_on_wheel_n(self) -> np.ndarray:
        """Contact force on the wheel as a 3-vector (N); the rail gets the opposite."""
        return self.normal_force_n * np.asarray(self.normal_vector, dtype=float)


@dataclass(frozen=True)
class HertzContact:
    """Hertz normal contact of a wheel on a rail (same elastic material for both bodies).

    Parameters (SI): wheel_rolling_radius_m (default 0.46, new 920 mm wheel),
    rail_head_transverse_radius_m (default 0.30, UIC60 head), wheel_transverse_radius_m
    (default inf, conical tread; negative = concave), rail_longitudinal_radius_m (default inf),
    youngs_modulus_pa (210e9), poisson_ratio (0.3).
    """

    wheel_rolling_radius_m: float = NOMINAL_WHEEL_RADIUS_M
    rail_head_transverse_radius_m: float = 0.30
    wheel_transverse_radius_m: float = math.inf
    rail_longitudinal_radius_m: float = math.inf
    youngs_modulus_pa: float = 210e9
    poisson_ratio: float = 0.3

    def __post_init__(self):
        _check_positive("wheel_rolling_radius_m", self.wheel_rolling_radius_m)
        _check_positive("rail_head_transverse_radius_m", self.rail_head_transverse_radius_m, allow_inf=True)
        _check_positive("rail_longitudinal_radius_m", self.rail_longitudinal_radius_m, allow_inf=True)
        _check_positive("youngs_modulus_pa", self.youngs_modulus_pa)
        w = float(self.wheel_transverse_radius_m)
        if math.isnan(w) or w == 0.0:
            raise ContactParameterError(
                f"wheel_transverse_radius_m = {self.wheel_transverse_radius_m!r} must be non-zero "
                "(positive convex, negative concave, inf conical)")
        nu = float(self.poisson_ratio)
        if not (0.0 <= nu < 0.5):
            raise ContactParameterError(f"poisson_ratio = {self.poisson_ratio!r} is outside [0, 0.5)")
        if self.curvature_b_per_m <= 0.0:
            raise ContactParameterError(
                f"wheel_transverse_radius_m = {w} makes the lateral relative curvature "
                f"B = {self.curvature_b_per_m:.4g} 1/m non-positive (conformal contact, not Hertzian); "
                f"a concave wheel radius must satisfy |R| > rail_head_transverse_radius_m")
        # solve the ellipse once (frozen: use object.__setattr__ for the cached constants)
        A, B = self.curvature_a_per_m, self.curvature_b_per_m
        g = semi_axis_ratio(max(A, B) / min(A, B))
        m = 1.0 - g * g
        object.__setattr__(self, "_g", g)
        object.__setattr__(self, "_K", float(ellipk(m)))
        object.__setattr__(self, "_E", float(ellipe(m)))
        rho = 2.0 / (A + B)
        ch = (4.0 * math.pi * self.combined_modulus_pa / 3.0) * math.sqrt(g) / (rho * self._E) \
            * (rho * self._E / (2.0 * g * self._K)) ** 1.5
        object.__setattr__(self, "_ch", ch)

    @classmethod
    def from_radii(cls, wheel_rolling_radius_m: float, rail_head_transverse_radius_m: float,
                   wheel_transverse_radius_m: float = math.inf, youngs_modulus_pa: float = 210e9,
                   poisson_ratio: float = 0.3) -> "HertzContact":
        return cls(wheel_rolling_radius_m=wheel_rolling_radius_m,
                   rail_head_transverse_radius_m=rail_head_transverse_radius_m,
                   wheel_transverse_radius_m=wheel_transverse_radius_m,
                   youngs_modulus_pa=youngs_modulus_pa, poisson_ratio=poisson_ratio)

    @classmethod
    def from_dict(cls, d: dict) -> "HertzContact":
        allowed = {f.name for f in fields(cls)}
        unknown = set(d) - allowed
        if unknown:
            raise ContactParameterError(f"unknown contact parameter(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
        return cls(**{k: (math.inf if isinstance(v, str) and v.lower() == "inf" else v) for k, v in d.items()})

    # --- geometry -------------------------------------------------------------------------
    @property
    def curvature_a_per_m(self) -> float:
        """A = (1/2)(1/R_wx + 1/R_rx): gap coefficient in the rolling direction (1/m)."""
        return 0.5 * (1.0 / self.wheel_rolling_radius_m + 1.0 / self.rail_longitudinal_radius_m)

    @property
    def curvature_b_per_m(self) -> float:
        """B = (1/2)(1/R_wy + 1/R_ry): lateral gap coefficient (1/m)."""
        return 0.5 * (1.0 / self.wheel_transverse_radius_m + 1.0 / self.rail_head_transverse_radius_m)

    @property
    def combined_modulus_pa(self) -> float:
        """E* = E / (2 (1 - nu^2)) for two identical bodies (Pa)."""
        return self.youngs_modulus_pa / (2.0 * (1.0 - self.poisson_ratio ** 2))

    @property
    def shear_modulus_pa(self) -> float:
        """G = E / (2 (1 + nu)) (Pa), for the tangential theory."""
        return self.youngs_modulus_pa / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def semi_axis_ratio(self) -> float:
        """g = minor/major semi-axis (<= 1)."""
        return self._g

    @property
    def a_over_b(self) -> float:
        """Rolling / lateral semi-axis ratio a/b (> 1 when the ellipse is long in x)."""
        return 1.0 / self._g if self.curvature_a_per_m <= self.curvature_b_per_m else self._g

    @property
    def _rho(self) -> float:
        return 2.0 / (self.curvature_a_per_m + self.curvature_b_per_m)

    @property
    def hertz_constant_n_per_m1_5(self) -> float:
        """C_H in F = C_H delta^1.5 (N/m^1.5)."""
        return self._ch

    # --- force-dependent quantities (vectorised over force) ----------------------------------
    def _c(self, force_n):
        f = np.asarray(force_n, dtype=float)
        if np.any(~np.isfinite(f)) or np.any(f < 0.0):
            raise ContactParameterError(f"force_n = {force_n!r} must be finite and >= 0")
        return np.cbrt(3.0 * f * self._rho * self._E / (4.0 * math.pi * self.combined_modulus_pa * math.sqrt(self._g)))

    def semi_axes(self, force_n):
        """(a, b): semi-axes in the rolling and lateral directions (m) at normal force F (N)."""
        c = self._c(force_n)
        major, minor = c / math.sqrt(self._g), c * math.sqrt(self._g)
        if self.curvature_a_per_m <= self.curvature_b_per_m:
            return major, minor
        return minor, major

    def approach(self, force_n):
        """Mutual approach delta = (F / C_H)^(2/3) (m)."""
        c = self._c(force_n)
        return 2.0 * (c * math.sqrt(self._g)) ** 2 * self._K / (self._rho * self._E)

    def max_pressure(self, force_n):
        """p0 = 3 F / (2 pi a b) (Pa); 0 at F = 0."""
        f = np.asarray(force_n, dtype=float)
        a, b = self.semi_axes(f)
        with np.errstate(invalid="ignore", divide="ignore"):
            p = np.where(f > 0.0, 3.0 * f / (2.0 * math.pi * a * b), 0.0)
        return p if p.ndim else float(p)

    def normal_force(self, delta_m):
        """F_n = C_H max(delta, 0)^1.5 (N), vectorised; exactly 0 without penetration."""
        if isinstance(delta_m, float):  # scalar fast path (called every step)
            return self.hertz_constant_n_per_m1_5 * delta_m * math.sqrt(delta_m) if delta_m > 0.0 else 0.0
        d = np.maximum(np.asarray(delta_m, dtype=float), 0.0)
        f = self.hertz_constant_n_per_m1_5 * d * np.sqrt(d)
        return f if f.ndim else float(f)

    def force_vector(self, delta_m, normal_vector=(0.0, 0.0, 1.0)) -> np.ndarray:
        """Force on the wheel as a 3-vector F_n n (N); shape (..., 3) for array delta."""
        n = np.asarray(normal_vector, dtype=float)
        n = n / np.linalg.norm(n)
        return np.multiply.outer(np.asarray(self.normal_force(delta_m)), n)

    def linearised_stiffness(self, force_n):
        """k = dF/d delta = 1.5 C_H^(2/3) F^(1/3) = 1.5 F / delta (N/m) at normal force F."""
        f = np.asarray(force_n, dtype=float)
        if np.any(~np.isfinite(f)) or np.any(f < 0.0):
            raise ContactParameterError(f"force_n = {force_n!r} must be finite and >= 0")
        k = 1.5 * self.hertz_constant_n_per_m1_5 ** (2.0 / 3.0) * np.cbrt(f)
        return k if k.ndim else float(k)

    def ellipse(self, force_n: float, normal_vector=(0.0, 0.0, 1.0)) -> ContactPatch:
        """Contact patch (semi-axes, approach, p0, normal) for one normal force F (N)."""
        f = float(force_n)
        a, b = self.semi_axes(f)
        n = np.asarray(normal_vector, dtype=float)
        n = n / np.linalg.norm(n)
        return ContactPatch(a_m=float(a), b_m=float(b), normal_force_n=f, approach_m=float(self.approach(f)),
                            max_pressure_pa=float(self.max_pressure(f)), normal_vector=tuple(float(v) for v in n))
