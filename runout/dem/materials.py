"""Contact materials and the mixing rule that turns a pair of them into contact parameters.

Two contact laws are provided:

:class:`LinearSpringDashpot`
    The seed's Cundall model (its eqs. iv.2–iv.9), corrected: a linear normal spring
    ``k_n δ`` with a viscous dashpot, a linear tangential spring with a Coulomb slider whose
    strength is ``μ |F_n| + c A_c`` (cohesion ``c`` acting on the contact area
    ``A_c = 2π R* δ``, the area of the lens cut by two overlapping spheres), and an optional
    elastic–plastic rolling spring.
:class:`HertzMindlin`
    Hertz normal force ``(4/3) E* √R* δ^{3/2}``, Mindlin no-slip tangential stiffness
    ``8 G* √(R* δ)`` with a Coulomb slider, and Tsuji-type damping
    ``η = α √(m* k) δ^{1/4}`` whose coefficient ``α`` is computed from the nominal
    restitution coefficient *exactly*: with that damping form the scaled impact equation
    ``x'' = −max(x^{3/2} + α x^{1/4} x', 0)`` (no attraction) does not depend on the impact
    speed, so ``e(α)`` is found by integrating it once (scipy ``solve_ivp``) and inverted.
    (Tsuji's published polynomial fit, used by LAMMPS 2021's ``damping tsuji``, gives
    e = 0.616 for a nominal 0.5 when the dashpot may pull at the end of the contact; the
    inversion here has no such error — see ``tests/dem``.)

Mixing rule for two particle materials A and B (documented contract)
--------------------------------------------------------------------
* linear: ``k_n = 2 k_A k_B / (k_A + k_B)`` (two half-springs in series, so equal
  materials give back ``k``), same for ``k_t``; damping ratios: arithmetic mean;
  friction, rolling friction and cohesion: geometric mean.
* Hertz: ``1/E* = (1 − ν_A²)/E_A + (1 − ν_B²)/E_B``,
  ``1/G* = 2(2 − ν_A)(1 + ν_A)/E_A + 2(2 − ν_B)(1 + ν_B)/E_B``; restitution, friction,
  rolling friction: geometric mean.
* The two materials of a pair must use the same law.

A wall takes the material it is given: a particle–wall contact uses the wall material's
parameters (stiffness, damping ratio or restitution, friction, rolling friction), with the
particle's mass as the effective mass. For a Hertz wall the effective moduli combine the
wall's and the particle's elastic constants when the particle material is Hertz as well
(a rigid wall is a wall with a very large Young's modulus), otherwise the wall's alone.

The damping ratio is ``ζ = c / (2 √(k m*))`` with the contact's effective mass ``m*``
(``m`` on a wall or on a fixed particle, ``m/2`` for two equal particles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from runout.dem._critical import step_coefficient

__all__ = [
    "LAW_HERTZ",
    "LAW_LINEAR",
    "NPARAM",
    "HertzMindlin",
    "LinearSpringDashpot",
    "Material",
    "damping_ratio_from_restitution",
    "pair_parameters",
    "restitution_from_damping_ratio",
    "tsuji_alpha",
    "tsuji_restitution",
    "wall_parameters",
]

LAW_LINEAR = 0
LAW_HERTZ = 1

# Layout of a contact-parameter vector (float64[NPARAM]) read by the kernels:
#  0 law            1 k_n | E*        2 k_t | G*       3 ζ_n | α_n     4 ζ_t | α_t
#  5 μ              6 μ_r             7 k_r/(k_t R*²)  8 ζ_r           9 cohesion c
# derived (filled by _derive): linear 10 2ζ_n√k_n, 11 2ζ_t√k_t, 12 1/k_t, 13 ½;
#                              Hertz  10 α_n √(4E*/3), 11 α_t √(8G*), 12 unused, 13 ⅖
# (13: the elastic normal energy is table[13] · F_el · δ)
# 14: the per-contact step check's coefficient K (runout.dem._critical.step_coefficient):
#     a contact is past its critical step when dt² K > m* (linear), dt² K √(R* δ) > m*
#     (Hertz)
NPARAM = 15


def _derive(p: np.ndarray) -> np.ndarray:
    """Fill the derived slots 10–14 (constants the kernel would otherwise recompute)."""
    if p[0] == LAW_LINEAR:
        p[10] = 2.0 * p[3] * math.sqrt(p[1])
        p[11] = 2.0 * p[4] * math.sqrt(p[2])
        p[12] = 1.0 / p[2] if p[2] > 0 else 0.0
        p[13] = 0.5
    else:
        p[10] = p[3] * math.sqrt(4.0 / 3.0 * p[1])
        p[11] = p[4] * math.sqrt(8.0 * p[2])
        p[12] = 0.0
        p[13] = 0.4
    p[14] = step_coefficient(p[0] == LAW_LINEAR, p[1], p[2], p[3])
    return p


def _check(name: str, value: float, *, low: float = 0.0, strict: bool = False, high=None):
    if not isinstance(value, int | float | np.floating | np.integer) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if strict and value <= low:
        raise ValueError(f"{name} must be > {low}, got {value!r}")
    if not strict and value < low:
        raise ValueError(f"{name} must be >= {low}, got {value!r}")
    if high is not None and value > high:
        raise ValueError(f"{name} must be <= {high}, got {value!r}")


def restitution_from_damping_ratio(damping_ratio: float) -> float:
    """Coefficient of restitution of a linear spring–dashpot contact.

    ``e = exp(−π ζ / √(1 − ζ²))`` for ``ζ < 1`` (the contact ends when the overlap returns
    to zero, tensile dashpot force allowed); 0 for ``ζ >= 1``.
    """
    if damping_ratio >= 1.0:
        return 0.0
    return math.exp(-math.pi * damping_ratio / math.sqrt(1.0 - damping_ratio**2))


def damping_ratio_from_restitution(restitution: float) -> float:
    """Inverse of :func:`restitution_from_damping_ratio`: ``ζ = −ln e / √(π² + ln² e)``."""
    _check("restitution", restitution, low=0.0, strict=True, high=1.0)
    le = math.log(restitution)
    return -le / math.sqrt(math.pi**2 + le**2)


def _tsuji_e_of_alpha(alpha: float, clamp: bool = True) -> float:
    """Restitution of the scaled Hertz–Tsuji impact ``x'' = −max(x^{3/2} + α x^{1/4} x', 0)``.

    ``clamp=False`` lets the dashpot pull at the end of the contact (as LAMMPS 2021 does).
    """
    from scipy.integrate import solve_ivp

    def rhs(_t, y):
        x = max(y[0], 0.0)
        f = x**1.5 + alpha * x**0.25 * y[1]
        return [y[1], -max(f, 0.0) if clamp else -f]

    def leave(_t, y):
        return y[0]

    leave.terminal = True
    leave.direction = -1
    sol = solve_ivp(
        rhs,
        (0.0, 60.0),
        [0.0, 1.0],
        method="DOP853",
        events=leave,
        rtol=1e-11,
        atol=1e-13,
        first_step=1e-4,
        max_step=0.2,
    )
    if sol.t_events[0].size == 0:  # captured: x'' stalls at rest, no rebound
        return 0.0
    return float(-sol.y_events[0][0][1])


def tsuji_restitution(alpha: float, clamp: bool = True) -> float:
    """Coefficient of restitution of the Hertz contact with Tsuji damping coefficient ``α``.

    ``clamp=False``: with a tensile dashpot force allowed at the end of the contact.
    """
    return 1.0 if alpha == 0.0 else _tsuji_e_of_alpha(alpha, clamp)


@lru_cache(maxsize=256)
def tsuji_alpha(restitution: float) -> float:
    """The Tsuji damping coefficient ``α`` that gives exactly ``restitution``.

    Solves ``e(α) = restitution`` (``e(α)`` from integrating the scaled impact equation).
    """
    _check("restitution", restitution, low=0.0, strict=True, high=1.0)
    if restitution == 1.0:
        return 0.0
    from scipy.optimize import brentq

    # e(α) decreases monotonically; first guess from the small-α linearisation
    hi = 20.0
    e_hi = _tsuji_e_of_alpha(hi)
    if restitution <= e_hi:
        raise ValueError(f"restitution {restitution} is below the supported minimum {e_hi:.4f}")
    return float(brentq(lambda a: _tsuji_e_of_alpha(a) - restitution, 0.0, hi, xtol=1e-13))


class Material:
    """Base class of the contact materials."""

    law: int = -1
    friction: float
    rolling_friction: float
    cohesion: float


@dataclass(frozen=True)
class LinearSpringDashpot(Material):
    """Linear spring–dashpot contact with a Coulomb slider, cohesion and rolling resistance.

    Parameters
    ----------
    normal_stiffness : float
        ``k_n`` (N/m).
    damping_ratio : float
        Normal damping ratio ``ζ = c_n / (2 √(k_n m*))``; restitution
        ``e = exp(−π ζ / √(1 − ζ²))``.
    tangential_stiffness_ratio : float
        ``k_t / k_n`` (2/7 makes the tangential and normal periods of a solid sphere equal).
    friction : float
        Coulomb friction coefficient ``μ = tan φ``.
    rolling_friction : float
        ``μ_r``: the rolling torque is limited to ``μ_r R* |F_n|``. 0 disables rolling
        resistance.
    cohesion : float
        Shear strength ``c`` (Pa) on the contact area (seed eq. iv.8).
    tangential_damping_ratio : float
        ``ζ_t = c_t / (2 √(k_t m*))``.
    rolling_stiffness_ratio : float
        ``k_r = rolling_stiffness_ratio · k_t R*²``.
    rolling_damping_ratio : float or None
        Viscous rolling damping as a fraction of critical ``2 √(k_r I_r)``; None: ``ζ``.
    """

    normal_stiffness: float
    damping_ratio: float = 0.0
    tangential_stiffness_ratio: float = 2.0 / 7.0
    friction: float = 0.5
    rolling_friction: float = 0.0
    cohesion: float = 0.0
    tangential_damping_ratio: float = 0.0
    rolling_stiffness_ratio: float = 1.0
    rolling_damping_ratio: float | None = None

    law = LAW_LINEAR

    def __post_init__(self):
        _check("normal_stiffness", self.normal_stiffness, strict=True)
        _check("damping_ratio", self.damping_ratio)
        _check("tangential_stiffness_ratio", self.tangential_stiffness_ratio)
        _check("friction", self.friction)
        _check("rolling_friction", self.rolling_friction)
        _check("cohesion", self.cohesion)
        _check("tangential_damping_ratio", self.tangential_damping_ratio)
        _check("rolling_stiffness_ratio", self.rolling_stiffness_ratio)
        if self.rolling_damping_ratio is not None:
            _check("rolling_damping_ratio", self.rolling_damping_ratio)

    @classmethod
    def from_restitution(cls, normal_stiffness: float, restitution: float, **kwargs):
        """The material whose normal impacts have coefficient of restitution ``restitution``."""
        return cls(normal_stiffness, damping_ratio_from_restitution(restitution), **kwargs)

    @property
    def restitution(self) -> float:
        """Coefficient of restitution of a normal impact."""
        return restitution_from_damping_ratio(self.damping_ratio)

    def vector(self) -> np.ndarray:
        """The kernel parameter vector of a contact of this material with itself or a wall."""
        p = np.zeros(NPARAM)
        p[0] = LAW_LINEAR
        p[1] = self.normal_stiffness
        p[2] = self.tangential_stiffness_ratio * self.normal_stiffness
        p[3] = self.damping_ratio
        p[4] = self.tangential_damping_ratio
        p[5] = self.friction
        p[6] = self.rolling_friction
        p[7] = self.rolling_stiffness_ratio
        rd = self.rolling_damping_ratio
        p[8] = self.damping_ratio if rd is None else rd
        p[9] = self.cohesion
        return _derive(p)


@dataclass(frozen=True)
class HertzMindlin(Material):
    """Hertz–Mindlin contact with restitution-based (Tsuji-type) damping.

    Parameters
    ----------
    youngs_modulus : float
        ``E`` (Pa).
    poisson_ratio : float
        ``ν`` (−1 < ν < 0.5).
    restitution : float
        Coefficient of restitution of a normal impact, 0 < e <= 1 (exact, see module doc).
    friction : float
        Coulomb friction coefficient.
    rolling_friction : float
        ``μ_r``, rolling torque limited to ``μ_r R* |F_n|``.
    cohesion : float
        Shear strength (Pa) on the contact area.
    rolling_stiffness_ratio : float
        ``k_r = rolling_stiffness_ratio · k_t R*²`` with the current Mindlin ``k_t``.
    rolling_damping_ratio : float
        Viscous rolling damping as a fraction of critical.
    """

    youngs_modulus: float
    poisson_ratio: float = 0.25
    restitution: float = 0.9
    friction: float = 0.5
    rolling_friction: float = 0.0
    cohesion: float = 0.0
    rolling_stiffness_ratio: float = 1.0
    rolling_damping_ratio: float = 0.3

    law = LAW_HERTZ

    def __post_init__(self):
        _check("youngs_modulus", self.youngs_modulus, strict=True)
        _check("poisson_ratio", self.poisson_ratio, low=-1.0, strict=True, high=0.5)
        _check("restitution", self.restitution, strict=True, high=1.0)
        _check("friction", self.friction)
        _check("rolling_friction", self.rolling_friction)
        _check("cohesion", self.cohesion)
        _check("rolling_stiffness_ratio", self.rolling_stiffness_ratio)
        _check("rolling_damping_ratio", self.rolling_damping_ratio)

    @property
    def shear_modulus(self) -> float:
        """``G = E / (2 (1 + ν))``."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    def compliance(self) -> tuple[float, float]:
        """``((1 − ν²)/E, 2 (2 − ν)(1 + ν)/E)``: the normal and tangential compliances."""
        e, nu = self.youngs_modulus, self.poisson_ratio
        return (1.0 - nu * nu) / e, 2.0 * (2.0 - nu) * (1.0 + nu) / e


def _hertz_vector(cn, ct, e, mu, mur, coh, krr, zr) -> np.ndarray:
    p = np.zeros(NPARAM)
    alpha = tsuji_alpha(e)
    p[0] = LAW_HERTZ
    p[1] = 1.0 / cn
    p[2] = 1.0 / ct
    p[3] = alpha
    p[4] = alpha
    p[5] = mu
    p[6] = mur
    p[7] = krr
    p[8] = zr
    p[9] = coh
    return _derive(p)


def pair_parameters(a: Material, b: Material) -> np.ndarray:
    """Contact-parameter vector of a particle of material ``a`` touching one of ``b``."""
    if a.law != b.law:
        raise ValueError(
            f"particle materials {a!r} and {b!r} use different contact laws; "
            "all particle materials in one simulation must use the same law"
        )
    if isinstance(a, LinearSpringDashpot) and isinstance(b, LinearSpringDashpot):
        pa, pb = a.vector(), b.vector()
        p = np.zeros(NPARAM)
        p[0] = LAW_LINEAR
        for idx in (1, 2):
            s = pa[idx] + pb[idx]
            p[idx] = 0.0 if s == 0.0 else 2.0 * pa[idx] * pb[idx] / s
        for idx in (3, 4, 7, 8):
            p[idx] = 0.5 * (pa[idx] + pb[idx])
        for idx in (5, 6, 9):
            p[idx] = math.sqrt(pa[idx] * pb[idx])
        return _derive(p)
    assert isinstance(a, HertzMindlin) and isinstance(b, HertzMindlin)
    ca, cb = a.compliance(), b.compliance()
    return _hertz_vector(
        ca[0] + cb[0],
        ca[1] + cb[1],
        math.sqrt(a.restitution * b.restitution),
        math.sqrt(a.friction * b.friction),
        math.sqrt(a.rolling_friction * b.rolling_friction),
        math.sqrt(a.cohesion * b.cohesion),
        0.5 * (a.rolling_stiffness_ratio + b.rolling_stiffness_ratio),
        0.5 * (a.rolling_damping_ratio + b.rolling_damping_ratio),
    )


def wall_parameters(wall: Material, particle: Material) -> np.ndarray:
    """Contact-parameter vector of a particle of material ``particle`` on a wall of ``wall``."""
    if isinstance(wall, LinearSpringDashpot):
        return wall.vector()
    assert isinstance(wall, HertzMindlin)
    cw = wall.compliance()
    if isinstance(particle, HertzMindlin):
        cp = particle.compliance()
        cn, ct = cw[0] + cp[0], cw[1] + cp[1]
    else:
        cn, ct = cw
    return _hertz_vector(
        cn,
        ct,
        wall.restitution,
        wall.friction,
        wall.rolling_friction,
        wall.cohesion,
        wall.rolling_stiffness_ratio,
        wall.rolling_damping_ratio,
    )
