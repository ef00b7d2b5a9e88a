"""Linear vertical vibration models: analytic transfer functions, state space and modes.

Two independent descriptions of the same linearised plant:

* the analytic transfer functions of digest §3.2/§3.3 — eqs. (7.19)–(7.24) for the tyre-sprung
  system and App. B.1 for the suspension heave — generalised to roll/pitch and to the SWIFT tyre
  (derivation in ``docs/vehicle-model.md`` §4);
* a MIMO state space assembled element by element (tyre, sidewall, residual spring, suspension,
  hexapod reaction, horizontal load transfer) in the generalised coordinates
  q = (z, φ, ϑ of the HBP at the CG, [z_W,1..3], [z_Be,1..3]).

The tests check that both agree, which is what makes either trustworthy.

Isolated excitation patterns (road height per wheel 1 front, 2 rear-left, 3 rear-right):
heave (1, 1, 1); roll (0, +1, −1); pitch (−1, +½, +½). The pitch pattern lifts the rear and
lowers the front so that ϑ (ISO, nose down positive) responds with the positive sign of (7.21).
Angles are in rad, angular accelerations in rad/s², heights in m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import brentq

from wmds_sim.core.params import VehicleParams
from wmds_sim.core.vertical_config import VerticalModelConfig, VerticalModelError

__all__ = [
    'DOFS',
    'INPUT_NAMES',
    'Mode',
    'StateSpace',
    'TransferFunction',
    'TyreLinearisation',
    'body_rotation_centre_height_m',
    'disturbance_tf',
    'excitation_pattern',
    'hbp_disturbance_tf',
    'linear_state_space',
    'linearise_tyre',
    'manipulation_hbp_tf',
    'manipulation_reaction_tf',
    'modes',
    'OUTPUT_NAMES',
    'pneumatic_residual_deflection',
    'solid_tyre_rolling_stiffness',
    'static_tilt_rad',
]

DOFS = ('heave', 'roll', 'pitch')

INPUT_NAMES: tuple[str, ...] = (
    *(f'road_z_{i}' for i in (1, 2, 3)),
    *(f'road_rate_{i}' for i in (1, 2, 3)),
    'hex_z', 'hex_roll', 'hex_pitch',
    'hex_rate_z', 'hex_rate_roll', 'hex_rate_pitch',
    'hex_acc_z', 'hex_acc_roll', 'hex_acc_pitch',
    *(f'force_x_{i}' for i in (1, 2, 3)),
    *(f'force_y_{i}' for i in (1, 2, 3)),
    'platform_acc_x', 'platform_acc_y',
)
"""Input order of :func:`linear_state_space`; the same order as the fields of VerticalInputs."""

OUTPUT_NAMES: tuple[str, ...] = (
    'subject_force_x', 'subject_force_y', 'subject_force_z',
    'subject_rate_roll', 'subject_rate_pitch',
    'subject_acc_roll', 'subject_acc_pitch',
    'hbp_force_x', 'hbp_force_y', 'hbp_force_z',
    'hbp_rate_roll', 'hbp_rate_pitch',
    'hbp_acc_roll', 'hbp_acc_pitch',
    'body_z', 'body_roll', 'body_pitch',
    *(f'wheel_load_{i}' for i in (1, 2, 3)),
    *(f'stroke_{i}' for i in (1, 2, 3)),
    *(f'tyre_deflection_{i}' for i in (1, 2, 3)),
    'htp_acc_z', 'htp_acc_roll', 'htp_acc_pitch',
    'hbp_acc_z',
)
"""Output order of :func:`linear_state_space`: deviations from the static equilibrium
(specific forces without the constant +g; wheel loads without the static load)."""

_ROOT3 = math.sqrt(3.0)


# --- records ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TransferFunction:
    """A SISO rational transfer function num(s)/den(s), coefficients highest power first."""

    num: np.ndarray
    den: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, 'num', np.atleast_1d(np.asarray(self.num, dtype=float)))
        object.__setattr__(self, 'den', np.atleast_1d(np.asarray(self.den, dtype=float)))

    def __call__(self, s: complex | np.ndarray) -> complex | np.ndarray:
        """Evaluate at the complex frequency ``s`` (rad/s)."""
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def freq_response(self, f_hz: float | np.ndarray) -> np.ndarray:
        """Complex response at the frequencies ``f_hz`` (Hz)."""
        return np.asarray(self(2j * np.pi * np.asarray(f_hz, dtype=float)))

    def poles(self) -> np.ndarray:
        """Roots of the denominator (rad/s)."""
        return np.roots(self.den)

    def zeros(self) -> np.ndarray:
        """Roots of the numerator (rad/s)."""
        return np.roots(self.num)


@dataclass(frozen=True)
class StateSpace:
    """Continuous-time x' = A x + B u, y = C x + D u with named inputs, outputs and states."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]

    def input_index(self, name: str) -> int:
        """Column of input ``name``."""
        try:
            return self.inputs.index(name)
        except ValueError:
            msg = f'input {name!r} unknown; inputs are {", ".join(self.inputs)}'
            raise VerticalModelError(msg) from None

    def output_index(self, name: str) -> int:
        """Row of output ``name``."""
        try:
            return self.outputs.index(name)
        except ValueError:
            msg = f'output {name!r} unknown; outputs are {", ".join(self.outputs)}'
            raise VerticalModelError(msg) from None

    def freq_response(self, f_hz: float | np.ndarray, input_weights: np.ndarray,
                      output: str, *, rate_weights: np.ndarray | None = None) -> np.ndarray:
        """Response of ``output`` to the input combination ``input_weights`` (len = inputs).

        ``rate_weights`` are multiplied by s (for inputs that are derivatives of the excitation,
        e.g. the road rate); together they describe one SISO excitation channel.
        """
        freqs = np.atleast_1d(np.asarray(f_hz, dtype=float))
        row = self.c[self.output_index(output)]
        d_row = self.d[self.output_index(output)]
        weights = np.asarray(input_weights, dtype=float)
        rates = np.zeros_like(weights) if rate_weights is None else np.asarray(rate_weights)
        eye = np.eye(self.a.shape[0])
        result = np.empty(freqs.size, dtype=complex)
        for k, f in enumerate(freqs):
            s = 2j * np.pi * f
            u = weights + s * rates
            x = np.linalg.solve(s * eye - self.a, self.b @ u)
            result[k] = row @ x + d_row @ u
        return result


class Mode(NamedTuple):
    """One eigenmode of the linearised plant."""

    name: str
    frequency_hz: float
    damping_ratio: float


class TyreLinearisation(NamedTuple):
    """Linearised tyre at one wheel load (per wheel)."""

    kind: str                    # 'solid' or 'pneumatic'
    stiffness_n_per_m: float     # solid: c_T; pneumatic: residual tangent stiffness k_r
    damping_n_s_per_m: float     # solid: d_T; pneumatic: d_Rsd
    sidewall_stiffness_n_per_m: float   # pneumatic c_Be (0 for solid)
    sidewall_damping_n_s_per_m: float   # pneumatic d_Be (0 for solid)
    belt_mass_kg: float          # pneumatic m_Be (0 for solid)
    static_deflection_m: float   # solid: tyre deflection; pneumatic: residual deflection
    sidewall_deflection_m: float  # pneumatic: F/c_Be (0 for solid)


# --- tyres --------------------------------------------------------------------------------------
def solid_tyre_rolling_stiffness(vehicle: VehicleParams, condition: str,
                                 wheel_load_n: float) -> float:
    """Tangent stiffness dF/dΔz of the rolling solid tyre k_Ro (c_T2 Δz² + c_T1 Δz) at a load.

    Equals sqrt(k_Ro² c_T1² + 4 k_Ro c_T2 F) (digest §1.2), in N/m.
    """
    _check_load(wheel_load_n)
    tyre = vehicle.solid_tyre.condition(condition)
    k_ro = tyre.roll_factor
    c1 = tyre.linear_stiffness_n_per_m
    c2 = tyre.quadratic_stiffness_n_per_m2
    return math.sqrt(k_ro ** 2 * c1 ** 2 + 4.0 * k_ro * c2 * wheel_load_n)


def _solid_deflection(vehicle: VehicleParams, condition: str, wheel_load_n: float) -> float:
    tyre = vehicle.solid_tyre.condition(condition)
    k_ro = tyre.roll_factor
    c1 = tyre.linear_stiffness_n_per_m
    c2 = tyre.quadratic_stiffness_n_per_m2
    if c2 == 0.0:
        return wheel_load_n / (k_ro * c1)
    return (-c1 + math.sqrt(c1 ** 2 + 4.0 * c2 * wheel_load_n / k_ro)) / (2.0 * c2)


def pneumatic_residual_deflection(vehicle: VehicleParams, wheel_load_n: float) -> float:
    """Deflection of the SWIFT residual spring k1 Δz + k2 Δz² + k3 Δz³ = F (m)."""
    _check_load(wheel_load_n)
    k1, k2, k3 = vehicle.pneumatic_tyre.residual_coefficients()
    if wheel_load_n == 0.0:
        return 0.0
    upper = wheel_load_n / k1
    return brentq(lambda x: k1 * x + k2 * x * x + k3 * x ** 3 - wheel_load_n, 0.0, upper,
                  xtol=1e-15, rtol=1e-14)


def linearise_tyre(vehicle: VehicleParams, config: VerticalModelConfig,
                   wheel_load_n: float) -> TyreLinearisation:
    """Linearise the configured tyre at ``wheel_load_n`` (N)."""
    _check_load(wheel_load_n)
    if config.tyre == 'solid':
        tyre = vehicle.solid_tyre.condition(config.tyre_condition)
        return TyreLinearisation(
            'solid', solid_tyre_rolling_stiffness(vehicle, config.tyre_condition, wheel_load_n),
            tyre.damping_n_s_per_m, 0.0, 0.0, 0.0,
            _solid_deflection(vehicle, config.tyre_condition, wheel_load_n), 0.0)
    tyre = vehicle.pneumatic_tyre
    k1, k2, k3 = tyre.residual_coefficients()
    deflection = pneumatic_residual_deflection(vehicle, wheel_load_n)
    tangent = k1 + 2.0 * k2 * deflection + 3.0 * k3 * deflection ** 2
    return TyreLinearisation(
        'pneumatic', tangent, tyre.residual_damping_n_s_per_m,
        tyre.sidewall_stiffness_n_per_m, tyre.sidewall_damping_n_s_per_m, tyre.belt_mass_kg,
        deflection, wheel_load_n / tyre.sidewall_stiffness_n_per_m)


def _check_load(wheel_load_n: float) -> None:
    if not (isinstance(wheel_load_n, (int, float)) and math.isfinite(wheel_load_n)
            and wheel_load_n >= 0.0):
        msg = f'wheel_load_n must be a finite number >= 0 N, got {wheel_load_n!r}'
        raise VerticalModelError(msg)


def _check_dof(dof: str) -> None:
    if dof not in DOFS:
        msg = f'dof must be one of {", ".join(DOFS)}, got {dof!r}'
        raise VerticalModelError(msg)


# --- excitation patterns and body geometry ------------------------------------------------
def excitation_pattern(dof: str) -> np.ndarray:
    """Road height per wheel (1 front, 2 rear-left, 3 rear-right) of an isolated excitation."""
    _check_dof(dof)
    return {'heave': np.array([1.0, 1.0, 1.0]),
            'roll': np.array([0.0, 1.0, -1.0]),
            'pitch': np.array([-1.0, 0.5, 0.5])}[dof]


def _wheel_rows(vehicle: VehicleParams) -> np.ndarray:
    """3×3: vertical displacement of wheel point i per body (z, φ, ϑ): z − x ϑ + y φ."""
    rows = np.empty((3, 3))
    for i, (x, y) in enumerate(vehicle.wheel_positions_m()):
        rows[i] = (1.0, y, -x)
    return rows


def _lever(vehicle: VehicleParams, dof: str) -> float:
    """κ = g_i/p_i: body-point displacement per body coordinate over the pattern value."""
    edge = vehicle.wheel_distance_m
    return {'heave': 1.0, 'roll': edge / 2.0, 'pitch': edge / _ROOT3}[dof]


def _body_inertias(vehicle: VehicleParams, config: VerticalModelConfig) -> tuple[
        np.ndarray, np.ndarray]:
    """(total body inertia, HTP inertia) for (z, φ, ϑ) of the configured body."""
    htp = np.array([vehicle.mass_htp_kg, vehicle.inertia_htp_x_kg_m2, vehicle.inertia_htp_y_kg_m2])
    if config.model == 'tyre_sprung':
        hbp = np.array([vehicle.mass_hbp_kg, vehicle.inertia_hbp_x_kg_m2,
                        vehicle.inertia_hbp_y_kg_m2])
    else:
        hbp = np.array([vehicle.sprung_hbp_mass_kg, vehicle.sprung_inertia_x_kg_m2,
                        vehicle.sprung_inertia_y_kg_m2])
    return hbp + htp, htp


def body_rotation_centre_height_m(vehicle: VehicleParams, config: VerticalModelConfig) -> float:
    """Height above the road of the point the body rolls and pitches about (m).

    The platform's horizontal motion is an input at the road plane; the tyres' horizontal
    stiffness holds the contact points there, so the body turns about the point whose horizontal
    motion the wheel kinematics leave at rest (docs/vehicle-model.md §2.7):

    * tyre-sprung body, or a suspension without kinematic support (vertical wheel travel, the
      prismatic joints of §8.8.1): the road plane, 0;
    * suspension with kinematic support: a stroke w moves the body radially by −tan ε0 · w at
      its wheel (the kinematics behind 8.39); the mean over the three wheels of that motion
      under roll or pitch is the motion of a centre ℓ tan ε0/(2√3) above the road, for both.
    """
    if config.model == 'suspension' and config.kinematic_support:
        return (vehicle.wheel_distance_m * math.tan(vehicle.suspension.support_angle_rad)
                / (2.0 * _ROOT3))
    return 0.0


# --- polynomial helpers (highest power first) ---------------------------------------------
def _padd(*polys: np.ndarray) -> np.ndarray:
    result = np.zeros(1)
    for poly in polys:
        result = np.polyadd(result, poly)
    return result


def _pmul(*polys: np.ndarray) -> np.ndarray:
    result = np.ones(1)
    for poly in polys:
        result = np.polymul(result, poly)
    return result


def _trim(poly: np.ndarray) -> np.ndarray:
    poly = np.asarray(poly, dtype=float)
    nonzero = np.flatnonzero(np.abs(poly) > 0.0)
    return poly[nonzero[0]:] if nonzero.size else np.zeros(1)


def _tyre_polynomials(lin: TyreLinearisation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N_T, N_P, Δ): rim force = (N_T z_road − (N_T + N_P) z_rim)/Δ.

    Solid: N_T = d_T s + c_T, N_P = 0, Δ = 1. SWIFT: with k_B = d_Be s + c_Be (sidewall),
    k_R = d_Rsd s + k_r (residual) and the belt mass m_Be, Δ = m_Be s² + k_B + k_R,
    N_T = k_B k_R, N_P = m_Be s² k_B (docs/vehicle-model.md §4.1).
    """
    k_r = np.array([lin.damping_n_s_per_m, lin.stiffness_n_per_m])
    if lin.kind == 'solid':
        return k_r, np.zeros(1), np.ones(1)
    k_b = np.array([lin.sidewall_damping_n_s_per_m, lin.sidewall_stiffness_n_per_m])
    mass = np.array([lin.belt_mass_kg, 0.0, 0.0])
    return _pmul(k_b, k_r), _pmul(mass, k_b), _padd(mass, k_b, k_r)


_S2 = np.array([1.0, 0.0, 0.0])


class _DofPolynomials(NamedTuple):
    road_num: np.ndarray    # body coordinate per road pattern amplitude: road_num/den
    den: np.ndarray
    den_hbp: np.ndarray     # den with the total inertia replaced by the HBP inertia
    htp_inertia: float
    hex_num_hbp: np.ndarray  # body coordinate per hexapod position: hex_num_hbp/den


def _dof_polynomials(vehicle: VehicleParams, config: VerticalModelConfig, dof: str,
                     wheel_load_n: float) -> _DofPolynomials:
    _check_dof(dof)
    lin = linearise_tyre(vehicle, config, wheel_load_n)
    n_t, n_p, delta = _tyre_polynomials(lin)
    index = DOFS.index(dof)
    inertia_total, inertia_htp = _body_inertias(vehicle, config)
    j_tot = inertia_total[index]
    j_tp = inertia_htp[index]
    j_bp = j_tot - j_tp
    kappa = _lever(vehicle, dof)
    p2 = float(np.sum(excitation_pattern(dof) ** 2))
    if config.model == 'tyre_sprung':
        # J Δ s² b = Gp N_T z − Gg (N_T + N_P) b − J_TP Δ s² q_hex, Gp = κ P2, Gg = κ² P2.
        stiff = _pmul(np.array([kappa ** 2 * p2]), _padd(n_t, n_p))
        den = _padd(_pmul(np.array([j_tot]), delta, _S2), stiff)
        den_hbp = _padd(_pmul(np.array([j_bp]), delta, _S2), stiff)
        road_num = _pmul(np.array([kappa * p2]), n_t)
        hex_num = _pmul(np.array([-j_tp]), delta, _S2)
        return _DofPolynomials(road_num, den, den_hbp, j_tp, hex_num)
    # Suspension: wheel pattern amplitude w and body coordinate b (docs §4.3):
    #   (m_W s² Δ + N_T + N_P + S Δ) w − κ S Δ b = N_T z
    #   −κ P2 S w + (J s² + κ² P2 S) b = −J_TP s² q_hex
    spring = np.array([vehicle.suspension_damping_n_s_per_m, vehicle.suspension_stiffness_n_per_m])
    a11 = _padd(_pmul(np.array([vehicle.wheel_mass_kg]), _S2, delta), n_t, n_p,
                _pmul(spring, delta))
    a12 = _pmul(np.array([-kappa]), spring, delta)
    a21 = _pmul(np.array([-kappa * p2]), spring)

    def a22(inertia: float) -> np.ndarray:
        return _padd(np.array([inertia, 0.0, 0.0]), _pmul(np.array([kappa ** 2 * p2]), spring))

    den = np.polysub(_pmul(a11, a22(j_tot)), _pmul(a12, a21))
    den_hbp = np.polysub(_pmul(a11, a22(j_bp)), _pmul(a12, a21))
    road_num = _pmul(np.array([-1.0]), a21, n_t)
    hex_num = _pmul(np.array([-j_tp]), _S2, a11)
    return _DofPolynomials(road_num, den, den_hbp, j_tp, hex_num)


def _normalised(num: np.ndarray, den: np.ndarray) -> TransferFunction:
    num = _trim(num)
    den = _trim(den)
    lead = den[0]
    return TransferFunction(num / lead, den / lead)


def disturbance_tf(vehicle: VehicleParams, config: VerticalModelConfig, dof: str,
                   wheel_load_n: float = 4000.0) -> TransferFunction:
    """Disturbance behaviour G_DB: road pattern amplitude (m) → HTP acceleration, hexapod fixed.

    Heave in m/s² per m, roll/pitch in rad/s² per m, for the isolated pattern of
    :func:`excitation_pattern`. Tyre-sprung solid reproduces (7.19)–(7.21); suspension heave
    reproduces App. B.1.
    """
    poly = _dof_polynomials(vehicle, config, dof, wheel_load_n)
    return _normalised(_pmul(poly.road_num, _S2), poly.den)


def hbp_disturbance_tf(vehicle: VehicleParams, config: VerticalModelConfig, dof: str,
                       wheel_load_n: float = 4000.0) -> TransferFunction:
    """Road pattern amplitude (m) → HBP acceleration (the OLC measurement), hexapod fixed.

    With the hexapod locked the HBP moves like the HTP (7.16–7.18), so this equals G_DB; it is
    provided separately because the OLC feeds back the HBP signal.
    """
    return disturbance_tf(vehicle, config, dof, wheel_load_n)


def manipulation_reaction_tf(vehicle: VehicleParams, config: VerticalModelConfig, dof: str,
                             wheel_load_n: float = 4000.0) -> TransferFunction:
    """Manipulation reaction behaviour G_MRB: actual hexapod position → HTP acceleration.

    Road fixed. Tyre-sprung solid reproduces (7.22)–(7.24); suspension heave App. B.1.
    """
    poly = _dof_polynomials(vehicle, config, dof, wheel_load_n)
    return _normalised(_pmul(poly.den_hbp, _S2), poly.den)


def manipulation_hbp_tf(vehicle: VehicleParams, config: VerticalModelConfig, dof: str,
                        wheel_load_n: float = 4000.0) -> TransferFunction:
    """Actual hexapod position → HBP acceleration (reaction of the base on the HTP inertia)."""
    poly = _dof_polynomials(vehicle, config, dof, wheel_load_n)
    return _normalised(_pmul(poly.hex_num_hbp, _S2), poly.den)


# --- MIMO state space ----------------------------------------------------------------------------
class _Assembly(NamedTuple):
    mass: np.ndarray          # n_q × n_q
    stiffness: np.ndarray
    damping: np.ndarray
    force_input: np.ndarray   # n_q × n_u generalised forces per input
    coord_names: tuple[str, ...]
    lin: TyreLinearisation
    # Linear maps used for outputs and by the nonlinear model: value = Sx @ [q; q̇] + Su @ u
    tyre_deflection: tuple[np.ndarray, np.ndarray]     # deviation of the contact deflection (3)
    tyre_deflection_rate: tuple[np.ndarray, np.ndarray]
    tyre_generalised: np.ndarray  # n_q × 3: generalised force per unit contact force
    sidewall_deflection: tuple[np.ndarray, np.ndarray]  # pneumatic rim–belt (3) or zeros
    stroke: tuple[np.ndarray, np.ndarray]                # suspension stroke (3) or zeros
    support_generalised: np.ndarray   # n_q × 3: generalised force per unit support force
    radial_force: np.ndarray         # 3 × n_u: radial body force per input (suspension)
    inertia_total: np.ndarray
    inertia_htp: np.ndarray


def _u(name: str) -> int:
    return INPUT_NAMES.index(name)


def _assemble(vehicle: VehicleParams, config: VerticalModelConfig,
              wheel_load_n: float) -> _Assembly:
    lin = linearise_tyre(vehicle, config, wheel_load_n)
    suspension = config.model == 'suspension'
    pneumatic = config.tyre == 'pneumatic'
    names = ['z', 'roll', 'pitch']
    if suspension:
        names += [f'z_W{i}' for i in (1, 2, 3)]
    if pneumatic:
        names += [f'z_Be{i}' for i in (1, 2, 3)]
    n_q = len(names)
    n_u = len(INPUT_NAMES)
    n_x = 2 * n_q
    inertia_total, inertia_htp = _body_inertias(vehicle, config)
    mass = np.zeros((n_q, n_q))
    mass[0:3, 0:3] = np.diag(inertia_total)
    stiffness = np.zeros((n_q, n_q))
    damping = np.zeros((n_q, n_q))
    force_input = np.zeros((n_q, n_u))
    wheel_rows = _wheel_rows(vehicle)

    def coord(index: int) -> np.ndarray:
        row = np.zeros(n_q)
        row[index] = 1.0
        return row

    body_points = [np.concatenate([wheel_rows[i], np.zeros(n_q - 3)]) for i in range(3)]
    offset = 3
    if suspension:
        for i in range(3):
            mass[offset + i, offset + i] = vehicle.wheel_mass_kg
        rims = [coord(offset + i) for i in range(3)]
        offset += 3
    else:
        rims = body_points
    if pneumatic:
        for i in range(3):
            mass[offset + i, offset + i] = lin.belt_mass_kg
        contacts = [coord(offset + i) for i in range(3)]
    else:
        contacts = rims

    def link(top: np.ndarray, bottom: np.ndarray, c: float, d: float) -> None:
        """Spring-damper pushing top up by c (bottom − top) + d (bottom' − top')."""
        lever = top - bottom
        stiffness[:] += c * np.outer(lever, lever)
        damping[:] += d * np.outer(lever, lever)

    tyre_generalised = np.zeros((n_q, 3))
    for i in range(3):
        contact = contacts[i]
        # residual spring or solid tyre: contact point ↔ road
        stiffness[:] += lin.stiffness_n_per_m * np.outer(contact, contact)
        damping[:] += lin.damping_n_s_per_m * np.outer(contact, contact)
        force_input[:, _u(f'road_z_{i + 1}')] += lin.stiffness_n_per_m * contact
        force_input[:, _u(f'road_rate_{i + 1}')] += lin.damping_n_s_per_m * contact
        tyre_generalised[:, i] = contact
        if pneumatic:
            link(rims[i], contacts[i], lin.sidewall_stiffness_n_per_m,
                 lin.sidewall_damping_n_s_per_m)
        if suspension:
            link(body_points[i], rims[i], vehicle.suspension_stiffness_n_per_m,
                 vehicle.suspension_damping_n_s_per_m)

    # Hexapod reaction (7.13–7.15): −J_TP q̈_hex on the HBP body coordinates.
    if config.hexapod == 'split':
        for k, name in enumerate(('hex_acc_z', 'hex_acc_roll', 'hex_acc_pitch')):
            force_input[k, _u(name)] -= inertia_htp[k]
    # Inertial load transfer (8.24/8.25): body moments of m a at the CG height above ground.
    if suspension:
        moment_mass = vehicle.sprung_mass_kg * vehicle.cg_height_body_m
    else:
        moment_mass = vehicle.mass_total_kg * vehicle.cg_height_total_m
    force_input[1, _u('platform_acc_y')] += moment_mass    # M_x = + h m a_y
    force_input[2, _u('platform_acc_x')] -= moment_mass    # M_y = − h m a_x

    # Kinematic force support (8.39): vertical force −tan ε · F_radial between wheel and body.
    support_generalised = np.zeros((n_q, 3))
    radial_force = np.zeros((3, n_u))
    if suspension and config.kinematic_support:
        tan_eps = math.tan(vehicle.suspension.support_angle_rad)
        for i, (x, y) in enumerate(vehicle.wheel_positions_m()):
            radius = math.hypot(x, y)
            e_x, e_y = x / radius, y / radius
            radial_force[i, _u(f'force_x_{i + 1}')] = e_x
            radial_force[i, _u(f'force_y_{i + 1}')] = e_y
            radial_force[i, _u('platform_acc_x')] = -vehicle.wheel_mass_kg * e_x
            radial_force[i, _u('platform_acc_y')] = -vehicle.wheel_mass_kg * e_y
            support_generalised[:, i] = body_points[i] - rims[i]
            force_input[:] += np.outer(support_generalised[:, i], -tan_eps * radial_force[i])

    zeros_u = np.zeros((3, n_u))

    def deflection_map(tops: list[np.ndarray], bottoms: list[np.ndarray] | None,
                       road: bool, rate: bool) -> tuple[np.ndarray, np.ndarray]:
        sx = np.zeros((3, n_x))
        su = zeros_u.copy()
        for i in range(3):
            diff = -tops[i] + (bottoms[i] if bottoms is not None else 0.0)
            if rate:
                sx[i, n_q:] = diff
            else:
                sx[i, :n_q] = diff
            if road:
                su[i, _u(f'road_{"rate" if rate else "z"}_{i + 1}')] = 1.0
        return sx, su

    tyre_deflection = deflection_map(contacts, None, True, False)
    tyre_deflection_rate = deflection_map(contacts, None, True, True)
    if pneumatic:
        sidewall = deflection_map(rims, contacts, False, False)
    else:
        sidewall = (np.zeros((3, n_x)), zeros_u.copy())
    if suspension:
        # stroke = z_W − z_BP at the wheel (+ compression)
        stroke = deflection_map(body_points, rims, False, False)
    else:
        stroke = (np.zeros((3, n_x)), zeros_u.copy())
    return _Assembly(mass, stiffness, damping, force_input, tuple(names), lin, tyre_deflection,
                     tyre_deflection_rate, tyre_generalised, sidewall, stroke,
                     support_generalised, radial_force, inertia_total, inertia_htp)


def _state_matrices(asm: _Assembly) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A, B and M⁻¹ of x = [q; q̇]."""
    n_q = asm.mass.shape[0]
    inv_mass = np.linalg.inv(asm.mass)
    a = np.zeros((2 * n_q, 2 * n_q))
    a[:n_q, n_q:] = np.eye(n_q)
    a[n_q:, :n_q] = -inv_mass @ asm.stiffness
    a[n_q:, n_q:] = -inv_mass @ asm.damping
    b = np.zeros((2 * n_q, len(INPUT_NAMES)))
    b[n_q:] = inv_mass @ asm.force_input
    return a, b, inv_mass


def _output_matrices(vehicle: VehicleParams, config: VerticalModelConfig, asm: _Assembly,
                     a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n_q = asm.mass.shape[0]
    n_x = 2 * n_q
    n_u = b.shape[1]   # may exceed len(INPUT_NAMES) by extra (residual-force) inputs

    def pad(matrix: np.ndarray) -> np.ndarray:
        return np.hstack([matrix, np.zeros((matrix.shape[0], n_u - matrix.shape[1]))])

    rows: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    acc_x, acc_u = a[n_q:n_q + 3], b[n_q:n_q + 3]          # q̈ of z, φ, ϑ
    pos_x = np.zeros((3, n_x))
    pos_x[:, :3] = np.eye(3)
    vel_x = np.zeros((3, n_x))
    vel_x[:, n_q:n_q + 3] = np.eye(3)
    split = config.hexapod == 'split'

    def hex_rows(prefix: str) -> np.ndarray:
        su = np.zeros((3, n_u))
        if split:
            for k, axis in enumerate(('z', 'roll', 'pitch')):
                su[k, _u(f'{prefix}{axis}')] = 1.0
        return su

    htp_acc = (acc_x, acc_u + hex_rows('hex_acc_'))
    htp_vel = (vel_x, hex_rows('hex_rate_'))
    platform = np.zeros((2, n_u))
    platform[0, _u('platform_acc_x')] = 1.0
    platform[1, _u('platform_acc_y')] = 1.0
    x_h, y_h, _ = vehicle.subject_offset_m
    # subject point (small angles): z̈ = z̈_TP + y φ̈_TP − x ϑ̈_TP; horizontally the body turns
    # about its rotation centre, the hexapod about its pivot, each with the head's height above:
    # ẍ = a_x + L_B ϑ̈_B + L_Hex ϑ̈_Hex, ÿ = a_y − L_B φ̈_B − L_Hex φ̈_Hex
    body_lever = vehicle.subject_height_m - body_rotation_centre_height_m(vehicle, config)
    hexapod_lever = vehicle.subject_height_m - vehicle.hexapod_pivot_height_m
    hex_acc = hex_rows('hex_acc_')
    rows['subject_force_x'] = (body_lever * acc_x[2],
                               platform[0] + body_lever * acc_u[2] + hexapod_lever * hex_acc[2])
    rows['subject_force_y'] = (-body_lever * acc_x[1],
                               platform[1] - body_lever * acc_u[1] - hexapod_lever * hex_acc[1])
    rows['subject_force_z'] = (htp_acc[0][0] + y_h * htp_acc[0][1] - x_h * htp_acc[0][2],
                               htp_acc[1][0] + y_h * htp_acc[1][1] - x_h * htp_acc[1][2])
    rows['subject_rate_roll'] = (htp_vel[0][1], htp_vel[1][1])
    rows['subject_rate_pitch'] = (htp_vel[0][2], htp_vel[1][2])
    rows['subject_acc_roll'] = (htp_acc[0][1], htp_acc[1][1])
    rows['subject_acc_pitch'] = (htp_acc[0][2], htp_acc[1][2])
    rows['hbp_force_x'] = (np.zeros(n_x), platform[0])
    rows['hbp_force_y'] = (np.zeros(n_x), platform[1])
    rows['hbp_force_z'] = (acc_x[0], acc_u[0])
    rows['hbp_rate_roll'] = (vel_x[1], np.zeros(n_u))
    rows['hbp_rate_pitch'] = (vel_x[2], np.zeros(n_u))
    rows['hbp_acc_roll'] = (acc_x[1], acc_u[1])
    rows['hbp_acc_pitch'] = (acc_x[2], acc_u[2])
    for k, axis in enumerate(('z', 'roll', 'pitch')):
        rows[f'body_{axis}'] = (pos_x[k], np.zeros(n_u))
    lin = asm.lin
    deflection_u = pad(asm.tyre_deflection[1])
    rate_u = pad(asm.tyre_deflection_rate[1])
    stroke_u = pad(asm.stroke[1])
    sidewall_u = pad(asm.sidewall_deflection[1])
    for i in range(3):
        load_x = (lin.stiffness_n_per_m * asm.tyre_deflection[0][i]
                  + lin.damping_n_s_per_m * asm.tyre_deflection_rate[0][i])
        load_u = lin.stiffness_n_per_m * deflection_u[i] + lin.damping_n_s_per_m * rate_u[i]
        rows[f'wheel_load_{i + 1}'] = (load_x, load_u)
        rows[f'stroke_{i + 1}'] = (asm.stroke[0][i], stroke_u[i])
        rows[f'tyre_deflection_{i + 1}'] = (
            asm.tyre_deflection[0][i] + asm.sidewall_deflection[0][i],
            deflection_u[i] + sidewall_u[i])
    rows['htp_acc_z'] = (htp_acc[0][0], htp_acc[1][0])
    rows['htp_acc_roll'] = (htp_acc[0][1], htp_acc[1][1])
    rows['htp_acc_pitch'] = (htp_acc[0][2], htp_acc[1][2])
    rows['hbp_acc_z'] = (acc_x[0], acc_u[0])
    c = np.array([rows[name][0] for name in OUTPUT_NAMES])
    d = np.array([rows[name][1] for name in OUTPUT_NAMES])
    return c, d


def linear_state_space(vehicle: VehicleParams, config: VerticalModelConfig,
                       wheel_load_n: float = 4000.0) -> StateSpace:
    """Linearised MIMO plant (deviations from the static equilibrium).

    Inputs :data:`INPUT_NAMES`, outputs :data:`OUTPUT_NAMES`, states q and q̇. The tyres are
    linearised at ``wheel_load_n`` (N); the support angle enters with its zero-stroke value.
    """
    asm = _assemble(vehicle, config, wheel_load_n)
    a, b, _ = _state_matrices(asm)
    c, d = _output_matrices(vehicle, config, asm, a, b)
    states = asm.coord_names + tuple(f'{name}_rate' for name in asm.coord_names)
    return StateSpace(a, b, c, d, INPUT_NAMES, OUTPUT_NAMES, states)


def modes(vehicle: VehicleParams, config: VerticalModelConfig,
          wheel_load_n: float = 4000.0) -> list[Mode]:
    """Eigenmodes of the linearised plant, sorted by natural frequency.

    Each mode is named after the coordinate group (body, wheel, belt) and the excitation
    pattern (heave, roll, pitch) holding the largest share of its kinetic energy.
    """
    asm = _assemble(vehicle, config, wheel_load_n)
    a, _, _ = _state_matrices(asm)
    n_q = asm.mass.shape[0]
    eigenvalues, vectors = np.linalg.eig(a)
    # orthonormal pattern bases of the wheel-level coordinates (heave, roll, pitch)
    patterns = np.array([excitation_pattern(dof) for dof in DOFS])
    patterns /= np.linalg.norm(patterns, axis=1, keepdims=True)
    result = []
    for value, vector in zip(eigenvalues, vectors.T, strict=True):
        if value.imag < -1e-9:
            continue
        velocity = vector[n_q:]
        energy = np.abs(velocity) ** 2 * np.diag(asm.mass)
        groups = [('body', slice(0, 3))]
        offset = 3
        if config.model == 'suspension':
            groups.append(('wheel hop', slice(offset, offset + 3)))
            offset += 3
        if config.tyre == 'pneumatic':
            groups.append(('belt', slice(offset, offset + 3)))
        shares = [float(np.sum(energy[sl])) for _, sl in groups]
        group_name, group_slice = groups[int(np.argmax(shares))]
        if group_name == 'body':
            axis = DOFS[int(np.argmax(energy[0:3]))]
        else:
            amplitude = np.abs(patterns @ vector[group_slice])
            axis = DOFS[int(np.argmax(amplitude))]
        magnitude = abs(value)
        frequency = magnitude / (2.0 * math.pi)
        ratio = -value.real / magnitude if magnitude > 0.0 else 1.0
        result.append(Mode(f'{group_name} {axis}', float(frequency), float(ratio)))
    result.sort(key=lambda mode: mode.frequency_hz)
    return result


def static_tilt_rad(vehicle: VehicleParams, config: VerticalModelConfig, acceleration_mps2: float,
                    direction_rad: float = 0.0, wheel_load_n: float | None = None) -> tuple[
                        float, float]:
    """Quasi-static (roll, pitch) of the HBP under a steady horizontal acceleration (rad).

    Solves K q = B u for the platform acceleration (and, with a suspension, the equal tyre
    forces m_tot a/3 of the EMC distribution, eq. 8.51).
    """
    load = vehicle.static_wheel_load_n if wheel_load_n is None else wheel_load_n
    asm = _assemble(vehicle, config, load)
    u = np.zeros(len(INPUT_NAMES))
    a_x = acceleration_mps2 * math.cos(direction_rad)
    a_y = acceleration_mps2 * math.sin(direction_rad)
    u[_u('platform_acc_x')] = a_x
    u[_u('platform_acc_y')] = a_y
    share = vehicle.mass_total_kg / 3.0
    for i in (1, 2, 3):
        u[_u(f'force_x_{i}')] = share * a_x
        u[_u(f'force_y_{i}')] = share * a_y
    q = np.linalg.solve(asm.stiffness, asm.force_input @ u)
    return float(q[1]), float(q[2])

