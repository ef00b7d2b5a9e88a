"""MORPHEUS reference parameters of the vertical vibration models (YAML section ``vehicle``).

The dissertation prints only part of the plant data (digest §1, §10 item 1). Every value that is
not printed is chosen so that the digest's calibration targets hold; the derivations and the
numbers that prove them are in ``docs/vehicle-model.md``.

Frames and signs (ISO 8855): x forward, y left, z up; roll φ about +x (left side up positive),
pitch ϑ about +y (nose down positive). The three wheels sit on an equilateral triangle of edge ℓ
around the platform CG: wheel 1 front at 0°, wheel 2 rear-left at 120°, wheel 3 rear-right at 240°.

Mass bookkeeping: ``mass_hbp_kg`` is everything below and including the hexapod bottom plate,
wheel units included; ``mass_htp_kg`` is the hexapod top plate with cockpit and subject. With a
suspension the unsprung wheel units (``wheel_mass_kg`` each) are taken out of the HBP body, so the total mass
is the same in every configuration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from wmds_sim.core.resources import package_path
from wmds_sim.core.schema import REQUIRED, ConfigError, from_mapping, load_yaml, param

__all__ = [
    'GRAVITY_MPS2',
    'SCHEMA_VERSION',
    'PneumaticTyreParams',
    'SolidTyreCondition',
    'SolidTyreParams',
    'SuspensionParams',
    'VehicleParams',
    'load_vehicle_parameters',
    'resolve_parameter_file',
    'vehicle_from_mapping',
]

GRAVITY_MPS2 = 9.81
"""Gravitational acceleration of the dissertation (m/s^2): the one value of the project — the
plant's world, the cueing, the controller and the evaluation all use it, so at rest the
measured specific force minus gravity is zero."""

SCHEMA_VERSION = 1
"""Version of the parameter-file layout understood by :func:`load_vehicle_parameters`."""

_DOC = 'docs/vehicle-model.md'


@dataclass(frozen=True, kw_only=True)
class SolidTyreCondition:
    """Static force law F = k_Ro (c_T2 Δz² + c_T1 Δz) of one wear state of the solid tyre."""

    linear_stiffness_n_per_m: float = param(
        REQUIRED, unit='N/m', gt=0.0, doc='c_T1, linear coefficient of the force law (4.1)',
        source='§4.1.1 (digest §1.2)')
    quadratic_stiffness_n_per_m2: float = param(
        REQUIRED, unit='N/m^2', ge=0.0, doc='c_T2, quadratic coefficient of the force law (4.1)',
        source='§4.1.1 (digest §1.2)')
    roll_factor: float = param(
        REQUIRED, unit='', gt=0.0, le=1.0, doc='k_Ro, multiplies the whole rolling tyre force',
        source='§4.1.2.2 (new); eq. 4.3 with k_c,red (worn), ' + _DOC)
    stiffness_reduction_factor: float = param(
        REQUIRED, unit='', gt=0.0, le=1.0,
        doc='k_c,red, rolling/static linearised stiffness ratio at the reference load',
        source='eq. 4.3 inverted for k_Ro = 0.49, ' + _DOC)
    damping_n_s_per_m: float = param(
        REQUIRED, unit='N s/m', ge=0.0, doc='d_T, viscous tyre damping',
        source='§4.1.2.3 ("0.95 Ns/m" read as 950 Ns/m, digest §10 item 4)')
    rubber_thickness_m: float = param(
        REQUIRED, unit='m', gt=0.0, doc='radial rubber thickness', source='§4.1.1')


@dataclass(frozen=True, kw_only=True)
class SolidTyreParams:
    """Gumasol press-on solid tyre ("Softy", slick) of the MORPHEUS prototype."""

    radius_m: float = param(REQUIRED, unit='m', gt=0.0, doc='tyre radius', source='§2.6.1.1')
    width_m: float = param(REQUIRED, unit='m', gt=0.0, doc='tread width', source='§2.6.1.1')
    friction_coefficient: float = param(
        REQUIRED, unit='', gt=0.0, doc='maximum friction coefficient μ_max', source='§2.6.1.1')
    reference_wheel_load_n: float = param(
        REQUIRED, unit='N', gt=0.0,
        doc='static wheel load of the §4.1 measurements (1052 kg · g / 3)', source='§4.1.1')
    new: SolidTyreCondition = param(REQUIRED, doc='new tyre (3 cm rubber)', source='§4.1.1')
    worn: SolidTyreCondition = param(REQUIRED, doc='worn tyre (2 cm rubber)', source='§4.1.1')

    def condition(self, name: str) -> SolidTyreCondition:
        """Return the parameters of wear state ``name`` ('new' or 'worn')."""
        if name == 'new':
            return self.new
        if name == 'worn':
            return self.worn
        msg = f'tyre_condition must be new or worn, got {name!r}'
        raise ConfigError(msg)


@dataclass(frozen=True, kw_only=True)
class PneumaticTyreParams:
    """SWIFT-type pneumatic tyre 205/60R15 91V at 2.2 bar (§6.1, eqs. 6.1–6.8)."""

    nominal_load_n: float = param(
        REQUIRED, unit='N', gt=0.0, doc='F0 (FNOMIN)', source='Pacejka 2006 Table A3.1')
    unloaded_radius_m: float = param(
        REQUIRED, unit='m', gt=0.0, doc='r0 (UNLOADED_RADIUS)', source='Pacejka 2006 Table A3.1')
    q_fz1: float = param(
        REQUIRED, unit='', gt=0.0, doc='linear vertical stiffness coefficient q_Fz1',
        source='from VERTICAL_STIFFNESS 209651 N/m and Q_FZ2 (TNO MF-Tyre 6.1 example), ' + _DOC)
    q_fz2: float = param(
        REQUIRED, unit='', ge=0.0, doc='quadratic vertical stiffness coefficient q_Fz2',
        source='TNO MF-Tyre 6.1 example 205/60R15 (Q_FZ2), ' + _DOC)
    belt_mass_kg: float = param(
        REQUIRED, unit='kg', gt=0.0, doc='m_Be, belt (ring) mass', source=_DOC)
    sidewall_stiffness_n_per_m: float = param(
        REQUIRED, unit='N/m', gt=0.0, doc='c_Be, vertical sidewall stiffness rim-belt',
        source='vertical belt mode 80 Hz at F0 (§6.1, §5.2.2.1), ' + _DOC)
    sidewall_damping_n_s_per_m: float = param(
        REQUIRED, unit='N s/m', ge=0.0, doc='d_Be, vertical sidewall damping',
        source='belt-mode damping ratio 0.05, ' + _DOC)
    residual_damping_n_s_per_m: float = param(
        REQUIRED, unit='N s/m', ge=0.0, doc='d_Rsd, residual (contact) damping',
        source='MF-Swift DAMP_RESIDUAL 0.002 s times k1, ' + _DOC)
    friction_coefficient: float = param(
        REQUIRED, unit='', gt=0.0, doc='friction coefficient μ', source='§5.2.2.1 (0.9–1.1)')

    def __post_init__(self) -> None:
        if self.sidewall_stiffness_n_per_m <= self.linear_stiffness_total_n_per_m:
            msg = (f'sidewall_stiffness_n_per_m must exceed q_fz1·F0/r0 = '
                   f'{self.linear_stiffness_total_n_per_m:.6g} N/m (eq. 6.6), got '
                   f'{self.sidewall_stiffness_n_per_m!r} N/m')
            raise ConfigError(msg)

    @property
    def linear_stiffness_total_n_per_m(self) -> float:
        """q_Fz1·F0/r0, the zero-load stiffness of the whole tyre (N/m)."""
        return self.q_fz1 * self.nominal_load_n / self.unloaded_radius_m

    @property
    def quadratic_stiffness_total_n_per_m2(self) -> float:
        """q_Fz2·F0/r0², the quadratic coefficient of the whole tyre (N/m^2)."""
        return self.q_fz2 * self.nominal_load_n / self.unloaded_radius_m ** 2

    def residual_coefficients(self) -> tuple[float, float, float]:
        """k1, k2, k3 of the residual spring, eqs. (6.6)–(6.8) (N/m, N/m^2, N/m^3).

        k3 carries the factor 2 of the third-order series inversion (the printed 6.8 lacks it;
        see ``docs/vehicle-model.md``), so that sidewall and residual spring in series reproduce
        the tyre law F = (q_Fz1 ρ/r0 + q_Fz2 ρ²/r0²) F0 to third order.
        """
        c_be = self.sidewall_stiffness_n_per_m
        k_lin = self.linear_stiffness_total_n_per_m
        k_quad = self.quadratic_stiffness_total_n_per_m2
        gap = c_be - k_lin
        k1 = c_be * k_lin / gap
        k2 = c_be ** 3 * k_quad / gap ** 3
        k3 = 2.0 * c_be ** 4 * k_quad ** 2 / gap ** 5
        return k1, k2, k3


@dataclass(frozen=True, kw_only=True)
class SuspensionParams:
    """Suspension with kinematic force support at DoF position 3 (ch. 8)."""

    natural_frequency_hz: float = param(
        REQUIRED, unit='Hz', gt=0.0, doc='f0 of the sprung body per wheel (8.2)', source='§8.2.4')
    damping_ratio: float = param(
        REQUIRED, unit='', gt=0.0, doc='D = d_S/(4π m_B f0) (8.3)', source='§8.2.4')
    support_angle_rad: float = param(
        REQUIRED, unit='rad', ge=-1.4, le=1.4,
        doc='support angle ε0 at zero stroke in the radial suspension plane',
        source='§8.6.2.1 (38.8° achieved, 39.6° target)')
    support_angle_gradient_rad_per_m: float = param(
        REQUIRED, unit='rad/m', doc='dε/dw at zero stroke (stroke + compression)',
        source='§8.6.2.1 (−44 °/m)')
    lever_ratio: float = param(
        REQUIRED, unit='', gt=0.0, doc='wheel travel / spring travel of the spring lever',
        source='§8.6.2.2')
    critical_stroke_m: float = param(
        REQUIRED, unit='m', lt=0.0, doc='stroke where dε/dw changes sign (acceptance limit)',
        source='§8.6.2.1 (−166 mm)')


@dataclass(frozen=True, kw_only=True)
class VehicleParams:
    """Masses, inertias, geometry and tyre/suspension data of the WMDS (section ``vehicle``)."""

    name: str = param('morpheus', doc='name of the parameter set')
    mass_hbp_kg: float = param(
        REQUIRED, unit='kg', gt=0.0, doc='m_BP, HBP and everything below it (wheel units incl.)',
        source='MRB zero 8.5 Hz at 4000 N (§7.3.2), ' + _DOC)
    mass_htp_kg: float = param(
        REQUIRED, unit='kg', gt=0.0, doc='m_TP, HTP with cockpit and subject',
        source='MRB pole 7.8 Hz at 4000 N (§7.3.2), ' + _DOC)
    wheel_mass_kg: float = param(
        REQUIRED, unit='kg', gt=0.0, doc='m_W = m_TS, unsprung wheel unit mass per wheel',
        source='§8.2.2, digest §1.1 (≈ 60 kg), ' + _DOC)
    inertia_hbp_x_kg_m2: float = param(
        REQUIRED, unit='kg m^2', gt=0.0, doc='J_BP,x about the CG', source=_DOC)
    inertia_hbp_y_kg_m2: float = param(
        REQUIRED, unit='kg m^2', gt=0.0, doc='J_BP,y about the CG', source=_DOC)
    inertia_hbp_z_kg_m2: float = param(
        REQUIRED, unit='kg m^2', gt=0.0, doc='J_BP,z about the CG', source=_DOC)
    inertia_htp_x_kg_m2: float = param(
        REQUIRED, unit='kg m^2', gt=0.0, doc='J_TP,x about the CG', source=_DOC)
    inertia_htp_y_kg_m2: float = param(
        REQUIRED, unit='kg m^2', gt=0.0, doc='J_TP,y about the CG', source=_DOC)
    inertia_htp_z_kg_m2: float = param(
        REQUIRED, unit='kg m^2', gt=0.0, doc='J_TP,z about the CG', source=_DOC)
    wheel_distance_m: float = param(
        REQUIRED, unit='m', gt=0.0, doc='ℓ, edge of the wheel triangle',
        source='tilts 0.15°/0.63° at 8 m/s² (§6.2), ' + _DOC)
    cg_height_total_m: float = param(
        REQUIRED, unit='m', gt=0.0, doc='h_CG,tot of the whole vehicle above ground',
        source='EMC reaches μ = 0.7 at 4.5 m/s² (eq. 8.55), ' + _DOC)
    cg_height_body_m: float = param(
        REQUIRED, unit='m', gt=0.0, doc='h_CG,B of the sprung body above ground',
        source='ε_opt = 39.6° (eq. 8.52), ' + _DOC)
    subject_offset_m: tuple[float, float, float] = param(
        REQUIRED, unit='m', doc='subject head point relative to the HTP CG (x, y, z)',
        source='§8.7.1 (head; offsets n.g.), ' + _DOC)
    htp_cg_height_m: float = param(
        REQUIRED, unit='m', gt=0.0,
        doc='h_TP, height of the HTP CG (cockpit and subject) above the road at the static '
            'equilibrium',
        source='subject CG from the 40 mm / 102.5 kg of §8.7.4.1 and seated anthropometry, '
               + _DOC)
    hexapod_pivot_height_m: float = param(
        REQUIRED, unit='m', gt=0.0,
        doc='height above the road of the point the hexapod turns the HTP about (centre of the '
            'top joint plane, as the hexapod kinematics turn it)',
        source='seat cushion below the subject CG minus the seat structure, ' + _DOC)
    solid_tyre: SolidTyreParams = param(REQUIRED, doc='solid tyre', source='§2.6.1.1, §4.1')
    pneumatic_tyre: PneumaticTyreParams = param(REQUIRED, doc='pneumatic tyre', source='§6.1')
    suspension: SuspensionParams = param(REQUIRED, doc='suspension', source='ch. 8')

    def __post_init__(self) -> None:
        if 3.0 * self.wheel_mass_kg >= self.mass_hbp_kg:
            msg = (f'wheel_mass_kg: three wheel units ({3.0 * self.wheel_mass_kg!r} kg) must be '
                   f'lighter than mass_hbp_kg = {self.mass_hbp_kg!r} kg')
            raise ConfigError(msg)
        if self.sprung_inertia_x_kg_m2 <= 0.0 or self.sprung_inertia_y_kg_m2 <= 0.0:
            msg = (f'inertia_hbp_x_kg_m2/inertia_hbp_y_kg_m2: must exceed the wheel-unit share '
                   f'm_W ℓ²/2 = {self.wheel_mass_kg * self.wheel_distance_m ** 2 / 2:.6g} kg m^2')
            raise ConfigError(msg)

    # --- derived quantities -------------------------------------------------------------------
    @property
    def mass_total_kg(self) -> float:
        """m_tot = m_BP + m_TP (kg)."""
        return self.mass_hbp_kg + self.mass_htp_kg

    @property
    def subject_height_m(self) -> float:
        """Height of the subject's head above the road at the static equilibrium (m)."""
        return self.htp_cg_height_m + self.subject_offset_m[2]

    @property
    def static_wheel_load_n(self) -> float:
        """Static load per wheel on a flat road, m_tot g / 3 (N)."""
        return self.mass_total_kg * GRAVITY_MPS2 / 3.0

    @property
    def sprung_mass_kg(self) -> float:
        """m_B = m_tot − 3 m_W, the body carried by the suspension springs (kg)."""
        return self.mass_total_kg - 3.0 * self.wheel_mass_kg

    @property
    def sprung_hbp_mass_kg(self) -> float:
        """HBP mass without the three unsprung wheel units (kg)."""
        return self.mass_hbp_kg - 3.0 * self.wheel_mass_kg

    @property
    def sprung_inertia_x_kg_m2(self) -> float:
        """J_BP,x without the wheel units (point masses at y = ±ℓ/2): J_BP,x − m_W ℓ²/2."""
        return self.inertia_hbp_x_kg_m2 - self.wheel_mass_kg * self.wheel_distance_m ** 2 / 2.0

    @property
    def sprung_inertia_y_kg_m2(self) -> float:
        """J_BP,y without the wheel units (Σ x_i² = ℓ²/2): J_BP,y − m_W ℓ²/2."""
        return self.inertia_hbp_y_kg_m2 - self.wheel_mass_kg * self.wheel_distance_m ** 2 / 2.0

    @property
    def suspension_stiffness_n_per_m(self) -> float:
        """c_S per wheel at the wheel from f0 (8.2) with m_B/3 per wheel (N/m)."""
        omega = 2.0 * math.pi * self.suspension.natural_frequency_hz
        return omega ** 2 * self.sprung_mass_kg / 3.0

    @property
    def suspension_damping_n_s_per_m(self) -> float:
        """d_S per wheel at the wheel from D (8.3): d_S = 4π m_B f0 D with m_B/3 per wheel."""
        susp = self.suspension
        return (4.0 * math.pi * self.sprung_mass_kg / 3.0
                * susp.natural_frequency_hz * susp.damping_ratio)

    def wheel_positions_m(self) -> tuple[tuple[float, float], ...]:
        """(x, y) of wheels 1–3 in the CG frame (digest wheel layout)."""
        edge = self.wheel_distance_m
        root3 = math.sqrt(3.0)
        return ((edge / root3, 0.0),
                (-edge / (2.0 * root3), edge / 2.0),
                (-edge / (2.0 * root3), -edge / 2.0))


def vehicle_from_mapping(mapping: object, *, where: str = 'vehicle') -> VehicleParams:
    """Build :class:`VehicleParams` from a mapping (the ``vehicle`` section)."""
    return from_mapping(VehicleParams, mapping, where=where)


def resolve_parameter_file(path_or_name: str | Path) -> Path:
    """Turn a parameter-set name ('morpheus') or a path into the path of a YAML file."""
    text = str(path_or_name)
    if isinstance(path_or_name, str) and '/' not in text and not text.endswith(('.yaml', '.yml')):
        candidate = package_path('wmds_sim', 'config', f'{text}.yaml')
        if not candidate.is_file():
            msg = f'parameter set {text!r} not found (looked for {candidate})'
            raise ConfigError(msg)
        return candidate
    return Path(path_or_name)


def load_vehicle_parameters(path_or_name: str | Path) -> VehicleParams:
    """Load and validate a vehicle parameter file.

    Parameters
    ----------
    path_or_name
        A path to a YAML file with ``schema_version: 1`` and a ``vehicle`` section, or the name
        of a shipped set ('morpheus'), found in the installed share directory of ``wmds_sim``
        (via ``ament_index_python``) or next to the package sources.

    Raises
    ------
    ConfigError
        If the file is missing, has another schema version, or a value is invalid; the message
        starts with the file's path and names the dotted key.
    """
    path = resolve_parameter_file(path_or_name)
    document = load_yaml(path)
    version = document.get('schema_version')
    if version != SCHEMA_VERSION:
        msg = f'{path}: schema_version must be {SCHEMA_VERSION}, got {version!r}'
        raise ConfigError(msg)
    unknown = sorted(set(document) - {'schema_version', 'vehicle'})
    if unknown:
        msg = f'{path}: {unknown[0]}: unknown top-level key; allowed are schema_version, vehicle'
        raise ConfigError(msg)
    if 'vehicle' not in document:
        msg = f'{path}: vehicle: missing required section'
        raise ConfigError(msg)
    try:
        return vehicle_from_mapping(document['vehicle'])
    except ConfigError as err:
        # Name the file: a system configuration may point at any of several parameter sets.
        msg = f'{path}: {err}'
        raise ConfigError(msg) from None
