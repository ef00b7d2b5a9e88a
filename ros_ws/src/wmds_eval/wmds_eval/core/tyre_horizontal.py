"""Isolated horizontal tyre analysis: wheel-load variations -> horizontal-force deviation.

Method (dissertation §3.5, §4.4.2, §6.2.2; digest §7.4 use 1)
--------------------------------------------------------------
The wheel loads F_z,i(t) of a vertical simulation drive an isolated longitudinal tyre model per
wheel: a wheel of inertia J under a constant drive moment T = m_i a_ref R_e ("ideal control":
the moment stays fixed), rolling at a constant speed V, with the transient (relaxation-length)
slip of the single-contact-point model (Pacejka & Besselink 2012, §7.2)

    sigma dk/dt + V k = R_e Omega - V,        J dOmega/dt = T - R_e F_x(k, F_z)

and the Magic Formula 5.2 pure longitudinal force with load-dependent peak and slip stiffness

    F_x = D sin(C atan(B k - E (B k - atan(B k)))),  D = (p_Dx1 + p_Dx2 df_z) F_z,
    K = F_z (p_Kx1 + p_Kx2 df_z) exp(p_Kx3 df_z),   B = K / (C D),   df_z = (F_z - F_z0) / F_z0.

The relaxation length follows the slip stiffness, sigma = K(F_z) / c_x (constant longitudinal
carcass stiffness c_x). m_i = F_z,i,stat / g is the mass share of the wheel. The produced
acceleration is a_i = F_x,i / m_i (per wheel) and sum F_x / sum m (platform); the deviation
delta_a = |a - a_ref| gives the Weber ratio of eq. 3.5 per a_ref.

The two states are integrated with the linearly implicit (Rosenbrock-) Euler method, which is
L-stable for the stiff slip mode (sigma / V is a few ms for the solid tyre), the input loads
held constant over a sample.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from wmds_sim.core.params import GRAVITY_MPS2
from wmds_sim.core.schema import ConfigError, param

from .weber import WeberConfig, weber_ratio

__all__ = [
    'PNEUMATIC_205_60_R15',
    'SOLID_SOFTY',
    'TYRES',
    'TyreError',
    'TyreHorizontalConfig',
    'TyreParameters',
    'TyreWeberResult',
    'evaluate_wheel_loads',
    'magic_formula_fx',
    'peak_slip',
    'simulate_constant_moment',
    'tyre_parameters',
]


class TyreError(ValueError):
    """An input of the isolated tyre analysis is invalid."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class TyreParameters:
    """Longitudinal MF 5.2 and transient parameters of one tyre (SI units)."""

    name: str
    nominal_load_n: float
    effective_radius_m: float
    wheel_inertia_kgm2: float
    carcass_stiffness_n_per_m: float
    p_cx1: float
    p_dx1: float
    p_dx2: float
    p_ex1: float
    p_ex2: float
    p_ex3: float
    p_ex4: float
    p_kx1: float
    p_kx2: float
    p_kx3: float
    source: str


SOLID_SOFTY = TyreParameters(
    name='solid',
    nominal_load_n=3440.0,
    effective_radius_m=0.147,
    wheel_inertia_kgm2=0.3,
    carcass_stiffness_n_per_m=1.0e6,
    p_cx1=1.65, p_dx1=0.8, p_dx2=-0.05, p_ex1=0.0, p_ex2=0.0, p_ex3=0.0, p_ex4=0.0,
    p_kx1=10.0, p_kx2=0.0, p_kx3=0.0,
    source=('Gumasol Softy 150 x 75 mm: radius, mu_max = 0.8 (dissertation §2.6.1.1), F_z0 = '
            'static load 1052 kg g / 3 (§4.1.1); R_e = 0.15 m - 2.6 mm static deflection; '
            'C = 1.65 (Pacejka typical), K/F_z = 10 ("low slip stiffness", §2.6.1.1), '
            'c_x, J and p_Dx2 assumed (docs/evaluation.md)'),
)

PNEUMATIC_205_60_R15 = TyreParameters(
    name='pneumatic',
    nominal_load_n=4000.0,
    effective_radius_m=0.30,
    wheel_inertia_kgm2=1.0,
    carcass_stiffness_n_per_m=3.5e5,
    p_cx1=1.579, p_dx1=1.0422, p_dx2=-0.08285, p_ex1=0.11113, p_ex2=0.3143, p_ex3=0.0,
    p_ex4=0.001719, p_kx1=21.687, p_kx2=13.728, p_kx3=-0.4098,
    source=('205/60R15 91V, 2.2 bar: MF 5.2 longitudinal coefficients of the TNO example tyre '
            'in Pacejka & Besselink 2012 (App. 3), F_z0 = 4000 N; R_e = 0.30 m of '
            'R_0 = 0.3135 m; c_x and J assumed (docs/evaluation.md)'),
)

TYRES: dict[str, TyreParameters] = {'solid': SOLID_SOFTY, 'pneumatic': PNEUMATIC_205_60_R15}


@dataclasses.dataclass(frozen=True, kw_only=True)
class TyreHorizontalConfig:
    """Isolated horizontal tyre analysis (§4.4.2).

    The tyre is not configured here: it is the run's tyre (``plant.vertical.tyre``), which the
    callers pass to :func:`evaluate_wheel_loads`, so the analysis cannot disagree with the
    plant that produced the wheel loads.
    """

    speed_mps: float = param(5.0, unit='m/s', gt=0.0, doc='constant rolling speed',
                             source='docs/evaluation.md (typical urban-course speed)')
    a_ref_mps2: tuple[float, ...] = param((1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0),
                                          unit='m/s^2', gt=0.0,
                                          doc='straight reference accelerations',
                                          source='dissertation §4.4.2, Fig. 4-12')
    quantiles: tuple[float, ...] = param((0.5, 0.9, 0.99, 1.0), ge=0.0, le=1.0,
                                         doc='Weber-ratio quantiles per a_ref',
                                         source='dissertation Fig. 4-12')
    max_step_s: float = param(0.001, unit='s', gt=0.0,
                              doc='largest integration step; slower load samples are linearly '
                                  'interpolated onto a finer grid',
                              source='docs/evaluation.md (slip time constant sigma/V ~ 7 ms)')

    def __post_init__(self) -> None:
        if not self.a_ref_mps2:
            msg = 'a_ref_mps2: give at least one reference acceleration'
            raise ConfigError(msg)


def _load_terms(fz: np.ndarray, tyre: TyreParameters) -> tuple[np.ndarray, ...]:
    dfz = (fz - tyre.nominal_load_n) / tyre.nominal_load_n
    peak = (tyre.p_dx1 + tyre.p_dx2 * dfz) * fz
    stiffness = fz * (tyre.p_kx1 + tyre.p_kx2 * dfz) * np.exp(tyre.p_kx3 * dfz)
    curvature = tyre.p_ex1 + tyre.p_ex2 * dfz + tyre.p_ex3 * dfz * dfz
    return dfz, peak, stiffness, curvature


def magic_formula_fx(slip: object, fz_n: object,
                     tyre: TyreParameters) -> tuple[np.ndarray, np.ndarray]:
    """MF 5.2 pure longitudinal force F_x (N) and dF_x/dslip (N) at ``slip`` and load F_z (N).

    A lifted wheel (F_z <= 0) transmits no force.
    """
    k = np.asarray(slip, dtype=float)
    fz = np.asarray(fz_n, dtype=float)
    loaded = fz > 0.0
    fz_safe = np.where(loaded, fz, tyre.nominal_load_n)
    _, peak, stiffness, curvature = _load_terms(fz_safe, tyre)
    c = tyre.p_cx1
    b = stiffness / (c * peak)
    e = np.minimum(curvature * (1.0 - tyre.p_ex4 * np.sign(k)), 1.0)
    u = b * k
    phi = u - e * (u - np.arctan(u))
    angle = c * np.arctan(phi)
    force = peak * np.sin(angle)
    dphi = b * (1.0 - e + e / (1.0 + u * u))
    derivative = peak * np.cos(angle) * c / (1.0 + phi * phi) * dphi
    return np.where(loaded, force, 0.0), np.where(loaded, derivative, 0.0)


def peak_slip(fz_n: object, tyre: TyreParameters) -> np.ndarray:
    """Slip of the force maximum at load F_z (N) (bisection on the sign of dF_x/dslip)."""
    fz = np.asarray(fz_n, dtype=float)
    low = np.zeros_like(fz)
    high = np.ones_like(fz)
    for _ in range(60):
        middle = 0.5 * (low + high)
        _, slope = magic_formula_fx(middle, fz, tyre)
        rising = slope > 0.0
        low = np.where(rising, middle, low)
        high = np.where(rising, high, middle)
    return 0.5 * (low + high)


def _steady_slip(force_n: np.ndarray, fz_n: np.ndarray,
                 tyre: TyreParameters) -> tuple[np.ndarray, np.ndarray]:
    """Slip giving ``force_n`` on the rising branch; clipped at the peak (flag True)."""
    k_peak = peak_slip(fz_n, tyre)
    f_peak, _ = magic_formula_fx(k_peak, fz_n, tyre)
    saturated = force_n >= f_peak
    low = np.zeros_like(force_n)
    high = np.broadcast_to(k_peak, force_n.shape).copy()
    for _ in range(60):
        middle = 0.5 * (low + high)
        force, _ = magic_formula_fx(middle, fz_n, tyre)
        below = force < force_n
        low = np.where(below, middle, low)
        high = np.where(below, high, middle)
    return np.where(saturated, k_peak, 0.5 * (low + high)), saturated


def simulate_constant_moment(wheel_loads_n: object, sample_rate_hz: float,
                             a_ref_mps2: object, tyre: TyreParameters, *,
                             speed_mps: float, static_loads_n: object | None = None,
                             substeps: int = 1,
                             gravity_mps2: float = GRAVITY_MPS2
                             ) -> tuple[np.ndarray, np.ndarray]:
    """Longitudinal tyre forces under constant drive moments and a varying wheel load.

    Parameters
    ----------
    wheel_loads_n
        (samples, wheels) vertical wheel loads, N.
    sample_rate_hz
        Sample rate of the loads, Hz.
    a_ref_mps2
        (refs,) reference accelerations; the moment of wheel i is m_i a_ref R_e with
        m_i = F_z,i,stat / g.
    static_loads_n
        (wheels,) static loads F_z,i,stat, N; default: the mean of each wheel's loads.

    Returns
    -------
    forces, saturated
        (samples, refs, wheels) F_x in N, and (refs, wheels) True where the demand exceeds the
        force peak at the static load (the wheel spins up; the result is a friction failure).
    """
    loads = np.asarray(wheel_loads_n, dtype=float)
    if loads.ndim == 1:
        loads = loads[:, None]
    if loads.ndim != 2 or loads.shape[0] < 2 or not np.all(np.isfinite(loads)):
        msg = (f'wheel_loads_n must be finite with shape (samples >= 2, wheels), got '
               f'{np.shape(wheel_loads_n)}')
        raise TyreError(msg)
    if not (isinstance(sample_rate_hz, (int, float)) and math.isfinite(sample_rate_hz)
            and sample_rate_hz > 0.0):
        msg = f'sample_rate_hz must be > 0 Hz, got {sample_rate_hz!r}'
        raise TyreError(msg)
    refs = np.asarray(a_ref_mps2, dtype=float).ravel()
    static = (loads.mean(axis=0) if static_loads_n is None
              else np.asarray(static_loads_n, dtype=float).ravel())
    if static.shape != (loads.shape[1],) or np.any(static <= 0.0):
        msg = f'static_loads_n must be > 0 N, one per wheel, got {static_loads_n!r}'
        raise TyreError(msg)
    mass = static / gravity_mps2  # (wheels,)
    radius, inertia = tyre.effective_radius_m, tyre.wheel_inertia_kgm2
    torque = mass[None, :] * refs[:, None] * radius  # (refs, wheels)
    target = torque / radius
    fz0 = np.broadcast_to(loads[0], target.shape)
    slip, _ = _steady_slip(target, fz0, tyre)
    _, saturated = _steady_slip(target, np.broadcast_to(static, target.shape), tyre)
    omega = speed_mps * (1.0 + slip) / radius
    h = 1.0 / (sample_rate_hz * substeps)
    forces = np.empty((loads.shape[0],) + target.shape)
    v = speed_mps
    for index in range(loads.shape[0]):
        fz = loads[index][None, :]
        force, slope = magic_formula_fx(slip, fz, tyre)
        forces[index] = force
        # Relaxation length sigma = K(F_z) / c_x; a lifted wheel keeps a 1 N floor.
        stiffness = _load_terms(np.maximum(fz, 1.0), tyre)[2]
        sigma = np.maximum(stiffness, 1.0) / tyre.carcass_stiffness_n_per_m
        for step in range(substeps):
            if step:
                force, slope = magic_formula_fx(slip, fz, tyre)
            f1 = (torque - radius * force) / inertia
            f2 = (radius * omega - v - v * slip) / sigma
            c12 = h * radius * slope / inertia
            c21 = h * radius / sigma
            c22 = 1.0 + h * v / sigma
            det = c22 + c12 * c21
            d_omega = (h * f1 * c22 - c12 * h * f2) / det
            d_slip = (h * f2 + c21 * h * f1) / det
            omega = omega + d_omega
            slip = slip + d_slip
    return forces, saturated


class TyreWeberResult(NamedTuple):
    """Weber ratios of the wheel-load-induced force deviation, per reference acceleration."""

    a_ref_mps2: np.ndarray  # (refs,)
    quantile_levels: tuple[float, ...]
    platform_quantiles: np.ndarray  # (refs, levels) of the platform kappa
    wheel_quantiles: np.ndarray  # (refs, wheels, levels) per-wheel kappa
    saturated: np.ndarray  # (refs, wheels) demand above the force peak
    platform_kappa: np.ndarray  # (samples, refs)
    tyre: str  # name of the tyre parameter set (TyreParameters.name)

    def to_dict(self) -> dict[str, object]:
        """Plain JSON-serialisable mapping."""
        return {
            'tyre': self.tyre,
            'a_ref_mps2': self.a_ref_mps2.tolist(),
            'quantile_levels': list(self.quantile_levels),
            'platform_quantiles': self.platform_quantiles.tolist(),
            'wheel_quantiles': self.wheel_quantiles.tolist(),
            'saturated': self.saturated.tolist(),
        }


def tyre_parameters(tyre: str | TyreParameters) -> TyreParameters:
    """The parameter set of a tyre name of the plant (``plant.vertical.tyre``), or ``tyre``."""
    if isinstance(tyre, TyreParameters):
        return tyre
    if not isinstance(tyre, str) or tyre not in TYRES:
        msg = f'tyre: expected one of {", ".join(TYRES)}, got {tyre!r}'
        raise TyreError(msg)
    return TYRES[tyre]


def evaluate_wheel_loads(wheel_loads_n: object, sample_rate_hz: float,
                         config: TyreHorizontalConfig | None = None,
                         weber: WeberConfig | None = None, *, tyre: str | TyreParameters,
                         static_loads_n: object | None = None) -> TyreWeberResult:
    """Weber-ratio quantiles of the horizontal-force deviation per a_ref (§4.4.2).

    Parameters
    ----------
    wheel_loads_n
        (samples, wheels) wheel loads, N, from the vertical simulation.
    sample_rate_hz
        Their sample rate, Hz.
    tyre
        The tyre that produced the loads: the run's ``plant.vertical.tyre`` (``'solid'`` or
        ``'pneumatic'``) or a :class:`TyreParameters` set.
    """
    config = config or TyreHorizontalConfig()
    weber = weber or WeberConfig()
    parameters = tyre_parameters(tyre)
    loads = np.asarray(wheel_loads_n, dtype=float)
    if loads.ndim == 1:
        loads = loads[:, None]
    refs = np.array(config.a_ref_mps2)
    if not (isinstance(sample_rate_hz, (int, float)) and math.isfinite(sample_rate_hz)
            and sample_rate_hz > 0.0):
        msg = f'sample_rate_hz must be > 0 Hz, got {sample_rate_hz!r}'
        raise TyreError(msg)
    factor = max(1, math.ceil(1.0 / (sample_rate_hz * config.max_step_s) - 1e-9))
    if factor > 1 and loads.shape[0] >= 2:
        # The contract's wheels/states runs at 100 Hz: interpolate the loads linearly so the
        # slip dynamics are integrated at <= max_step_s; every fine sample counts in the
        # quantiles (equal time weight).
        coarse = np.arange(loads.shape[0])
        fine = np.arange((loads.shape[0] - 1) * factor + 1) / factor
        loads = np.stack([np.interp(fine, coarse, loads[:, i]) for i in range(loads.shape[1])],
                         axis=1)
        if static_loads_n is None:
            static_loads_n = np.asarray(wheel_loads_n, dtype=float).reshape(
                -1, loads.shape[1]).mean(axis=0)
    forces, saturated = simulate_constant_moment(
        loads, sample_rate_hz * factor, refs, parameters, speed_mps=config.speed_mps,
        static_loads_n=static_loads_n, gravity_mps2=weber.gravity_mps2)
    static = loads.mean(axis=0) if static_loads_n is None else np.asarray(static_loads_n, float)
    mass = static / weber.gravity_mps2
    wheel_accel = forces / mass[None, None, :]
    platform_accel = forces.sum(axis=2) / mass.sum()
    refs_b = refs[None, :]
    wheel_kappa = weber_ratio(np.abs(wheel_accel - refs_b[..., None]),
                              np.broadcast_to(refs_b[..., None], wheel_accel.shape),
                              a_pt_mps2=weber.a_pt_mps2, k_weber=weber.k_weber)
    platform_kappa = weber_ratio(np.abs(platform_accel - refs_b),
                                 np.broadcast_to(refs_b, platform_accel.shape),
                                 a_pt_mps2=weber.a_pt_mps2, k_weber=weber.k_weber)
    levels = config.quantiles
    platform_q = np.quantile(platform_kappa, levels, axis=0).T  # (refs, levels)
    wheel_q = np.moveaxis(np.quantile(wheel_kappa, levels, axis=0), 0, -1)  # (refs, wheels, L)
    return TyreWeberResult(refs, tuple(levels), platform_q, wheel_q, saturated, platform_kappa,
                           parameters.name)
