"""Base classes of the rheological models and the checks of their inputs.

Conventions (see ``DESIGN.md``): angles in degrees, everything else SI. Steady
uniform flow of bed-normal depth ``h`` on an infinite slope ``θ``: shear stress
``ρ g (h − y) sinθ`` and compressive bed-normal stress ``ρ g (h − y) cosθ`` at
height ``y`` above the bed.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import fields
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from runout.constants import GRAVITY
from runout.rheology._steady import solve_drive

__all__ = ["NoSteadyStateError", "Rheology"]

FloatArray = NDArray[np.float64]


class NoSteadyStateError(ValueError):
    """Raised when a model has no steady uniform flow to describe."""


def _scalar_or_array(a: np.ndarray):
    return a[()] if a.ndim == 0 else a


def _finite_array(name: str, value: ArrayLike) -> FloatArray:
    a = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return a


def check_depth(depth: ArrayLike) -> FloatArray:
    """Bed-normal depth as a float array; must be finite and >= 0."""
    h = _finite_array("depth", depth)
    if np.any(h < 0.0):
        raise ValueError(f"depth must be >= 0 m, got {depth!r}")
    return h


def check_slope(slope: ArrayLike) -> FloatArray:
    """Slope angle in degrees as a float array; must lie in [0°, 90°)."""
    s = _finite_array("slope", slope)
    if np.any((s < 0.0) | (s >= 90.0)):
        raise ValueError(f"slope must lie in [0, 90) degrees, got {slope!r}")
    return s


def check_speed(speed: ArrayLike) -> FloatArray:
    """Mean velocity (a speed) as a float array; must be finite and >= 0."""
    u = _finite_array("mean_velocity", speed)
    if np.any(u < 0.0):
        raise ValueError(
            f"mean_velocity must be >= 0 m/s (it is a speed; the stress opposes motion), "
            f"got {speed!r}"
        )
    return u


class Rheology(ABC):
    """Common interface of all rheological models (frozen dataclasses).

    Subclasses provide the constitutive law, the steady uniform flow on an infinite
    slope and the depth-averaged basal closure, in vectorised numpy form and as an
    integer kind plus a parameter vector for the Numba kernels
    (:func:`runout.rheology.kernels.basal_resistance`).
    """

    kind: ClassVar[int]
    has_yield_stress: ClassVar[bool] = False

    # -- parameters -----------------------------------------------------------------
    def __post_init__(self) -> None:
        self._validate()

    @abstractmethod
    def _validate(self) -> None:
        """Check and normalise the parameters (raise ``ValueError`` naming them)."""

    def _set(self, name: str, value: float) -> None:
        object.__setattr__(self, name, value)

    @property
    def name(self) -> str:
        """Name of the model (the class name)."""
        return type(self).__name__

    def parameters(self) -> dict[str, float]:
        """The model parameters as a dictionary ``{name: value}``."""
        return {f.name: getattr(self, f.name) for f in fields(self)}  # type: ignore[arg-type]

    # -- Numba form -------------------------------------------------------------------
    @abstractmethod
    def _kernel_parameters(self) -> tuple[float, ...]:
        """Parameter vector of the Numba form (density first)."""

    def numba_form(self) -> tuple[int, FloatArray]:
        """Integer kind and float64 parameter vector for the Numba kernels.

        Returns
        -------
        kind : int
            Model identifier understood by :func:`runout.rheology.kernels.basal_resistance`.
        params : ndarray of float64
            Parameter vector; ``params[0]`` is the density.
        """
        return self.kind, np.array(self._kernel_parameters(), dtype=np.float64)

    # -- constitutive law ---------------------------------------------------------------
    @abstractmethod
    def shear_stress(self, shear_rate: ArrayLike, normal_stress: ArrayLike = 0.0):
        """Shear stress (Pa) of the constitutive law.

        Parameters
        ----------
        shear_rate : array_like
            Shear rate du/dy (1/s). The law is extended as an odd function to
            negative rates; at zero rate it returns the yield value.
        normal_stress : array_like, optional
            Compressive normal stress on the shear plane (Pa, positive in compression).
        """

    # -- steady uniform flow ------------------------------------------------------------
    def velocity_profile(self, y: ArrayLike, depth: ArrayLike, slope: ArrayLike):
        """Velocity (m/s) at height ``y`` above the bed in steady uniform flow.

        Parameters
        ----------
        y : array_like
            Bed-normal height above the bed (m), ``0 <= y <= depth``.
        depth : array_like
            Bed-normal flow depth (m).
        slope : array_like
            Slope angle (degrees).
        """
        raise self._no_steady_state()

    def surface_velocity(self, depth: ArrayLike, slope: ArrayLike):
        """Free-surface velocity (m/s) of steady uniform flow."""
        raise self._no_steady_state()

    def mean_velocity(self, depth: ArrayLike, slope: ArrayLike):
        """Depth-averaged velocity (m/s) of steady uniform flow."""
        raise self._no_steady_state()

    _no_steady_reason: ClassVar[str] = ""

    def _no_steady_state(self) -> NoSteadyStateError:
        reason = f": {self._no_steady_reason}" if self._no_steady_reason else ""
        return NoSteadyStateError(
            f"{self.name} has no steady uniform flow on an infinite slope{reason}"
        )

    @abstractmethod
    def basal_shear_stress(self, depth: ArrayLike, mean_velocity: ArrayLike, slope: ArrayLike):
        """Depth-averaged closure: bed shear stress (Pa) for a depth and mean speed.

        The bed shear stress of steady uniform flow with bed-normal depth ``depth`` and
        mean velocity ``mean_velocity``; the slope enters only through the bed-normal
        stress ``ρ g h cosθ``. At zero velocity it is the static (yield) value.
        ``basal_shear_stress(h, mean_velocity(h, θ), θ) == ρ g h sinθ`` wherever the
        layer flows.

        Parameters
        ----------
        depth : array_like
            Bed-normal depth (m), >= 0.
        mean_velocity : array_like
            Depth-averaged speed (m/s), >= 0; the stress opposes the motion.
        slope : array_like
            Slope angle (degrees) that sets the bed-normal stress.
        """

    def stopping_depth(self, slope: ArrayLike):
        """Depth (m) below which a layer on this slope stays at rest.

        ``0`` where any layer flows, ``inf`` where no layer flows (for example on a
        slope flatter than the friction angle, or on flat ground).
        """
        s = check_slope(slope)
        return _scalar_or_array(np.where(s > 0.0, 0.0, np.inf))

    def _unit_weight(self) -> float:
        return self.density * GRAVITY  # type: ignore[attr-defined]


class ShearFlowRheology(Rheology):
    """A model whose steady flow is a sheared basal layer under an optional plug.

    Subclasses give the yield stress ``τ0``, the shear-rate law through
    ``_profile``/``_surface``/``_integral`` for a sheared-layer thickness ``H`` and a
    drive ``G`` (Pa/m: shear stress gradient available to the rate-dependent part),
    and optionally a pressure-dependent part ``_pressure_gradient`` of the stress.
    """

    @property
    @abstractmethod
    def _tau0(self) -> float:
        """Yield stress τ0 (Pa) of the sheared layer."""

    def _pressure_gradient(self, cos_slope: FloatArray) -> FloatArray:
        """Part of the shear-stress gradient (Pa/m) taken by pressure-dependent friction."""
        return np.zeros_like(cos_slope)

    @abstractmethod
    def _profile(self, y: FloatArray, H: FloatArray, G: FloatArray) -> FloatArray: ...

    @abstractmethod
    def _surface(self, H: FloatArray, G: FloatArray) -> FloatArray: ...

    @abstractmethod
    def _integral(self, H: FloatArray, G: FloatArray) -> FloatArray:
        """``∫₀ᴴ u dy`` of the sheared layer."""

    @abstractmethod
    def _drive_lower_bound(self, depth: float, speed: float) -> float:
        """A drive excess over the yield drive that gives at most ``speed``."""

    def _explicit_drive(self, depth: FloatArray, speed: FloatArray) -> FloatArray | None:
        """Closed-form inverse of the mean velocity, where one exists."""
        return None

    # -- steady flow -----------------------------------------------------------------
    def _drive(self, slope_deg: FloatArray) -> FloatArray:
        th = np.radians(slope_deg)
        return self._unit_weight() * np.sin(th) - self._pressure_gradient(np.cos(th))

    def _sheared_thickness(self, depth: FloatArray, G: FloatArray) -> FloatArray:
        # (a drive G barely above 0 overflows tau0 / G to inf: H is then 0, as it must be)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            H = np.where(G > 0.0, depth - self._tau0 / np.where(G > 0.0, G, 1.0), 0.0)
        return np.clip(H, 0.0, depth)

    def _mean_from(self, depth: FloatArray, H: FloatArray, G: FloatArray) -> FloatArray:
        """Mean velocity of a layer of ``depth`` sheared over ``H`` by drive ``G``."""
        Gs = np.where(H > 0.0, G, 1.0)
        us = np.where(H > 0.0, self._surface(H, Gs), 0.0)
        total = np.where(H > 0.0, self._integral(H, Gs), 0.0) + (depth - H) * us
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(depth > 0.0, total / np.where(depth > 0.0, depth, 1.0), 0.0)

    def _mean_of_drive(self, depth: FloatArray, G: FloatArray) -> FloatArray:
        return self._mean_from(depth, self._sheared_thickness(depth, G), G)

    def _mean_of_excess(self, depth: float, excess: float) -> float:
        """Mean velocity at drive ``τ0/h + excess``; ``H = h·excess/G`` keeps precision."""
        G = self._tau0 / depth + excess
        H = depth * excess / G
        return float(self._mean_from(np.array(depth), np.array(H), np.array(G)))

    def velocity_profile(self, y, depth, slope):
        h = check_depth(depth)
        yy = _finite_array("y", y)
        yy, h, s = np.broadcast_arrays(yy, h, check_slope(slope))
        if np.any((yy < 0.0) | (yy > h * (1.0 + 1e-12))):
            raise ValueError("y must lie within the layer, 0 <= y <= depth")
        G = self._drive(s)
        H = self._sheared_thickness(h, G)
        Gs = np.where(H > 0.0, G, 1.0)
        u = np.where(H > 0.0, self._profile(np.minimum(yy, h), H, Gs), 0.0)
        return _scalar_or_array(u)

    def surface_velocity(self, depth, slope):
        h, s = np.broadcast_arrays(check_depth(depth), check_slope(slope))
        G = self._drive(s)
        H = self._sheared_thickness(h, G)
        us = np.where(H > 0.0, self._surface(H, np.where(H > 0.0, G, 1.0)), 0.0)
        return _scalar_or_array(us)

    def mean_velocity(self, depth, slope):
        h, s = np.broadcast_arrays(check_depth(depth), check_slope(slope))
        return _scalar_or_array(self._mean_of_drive(h, self._drive(s)))

    def basal_shear_stress(self, depth, mean_velocity, slope):
        h, u, s = np.broadcast_arrays(
            check_depth(depth), check_speed(mean_velocity), check_slope(slope)
        )
        shape = h.shape
        h, u, s = h.ravel(), u.ravel(), s.ravel()
        static = self._tau0 + h * self._pressure_gradient(np.cos(np.radians(s)))
        moving = (u > 0.0) & (h > 0.0)
        excess = np.zeros_like(h)  # h·(G − τ0/h): shear stress above the static value
        with np.errstate(divide="ignore", invalid="ignore"):
            explicit = self._explicit_drive(h, u)
        if explicit is not None:
            excess[moving] = h[moving] * explicit[moving]
        else:
            for i in np.flatnonzero(moving):
                hi, ui = float(h[i]), float(u[i])

                def mean(e: float, hi: float = hi) -> float:
                    return self._mean_of_excess(hi, e)

                excess[i] = hi * solve_drive(mean, ui, self._drive_lower_bound(hi, ui))
        tau = np.where((u > 0.0) & (h == 0.0), np.inf, static + excess)
        return _scalar_or_array(tau.reshape(shape))

    def stopping_depth(self, slope):
        G = self._drive(check_slope(slope))
        with np.errstate(divide="ignore"):
            out = np.where(G > 0.0, self._tau0 / np.where(G > 0.0, G, 1.0), np.inf)
        return _scalar_or_array(out)
