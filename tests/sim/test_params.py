"""MORPHEUS reference parameters: loading, validation and the calibration targets they encode."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.optimize import brentq

from wmds_sim.core.params import (
    GRAVITY_MPS2,
    VehicleParams,
    load_vehicle_parameters,
    resolve_parameter_file,
)
from wmds_sim.core.schema import ConfigError
from wmds_sim.core.suspension import (
    emc_friction_utilisation,
    emc_limit_acceleration_mps2,
    optimal_support_angle_emc_rad,
)

SHIPPED = Path(__file__).resolve().parents[2] / 'ros_ws/src/wmds_sim/config/morpheus.yaml'


@pytest.fixture(scope='module')
def vehicle() -> VehicleParams:
    return load_vehicle_parameters('morpheus')


def _document() -> dict:
    return yaml.safe_load(SHIPPED.read_text(encoding='utf-8'))


def _write(tmp_path: Path, document: dict) -> Path:
    path = tmp_path / 'vehicle.yaml'
    path.write_text(yaml.safe_dump(document), encoding='utf-8')
    return path


# --- loading ----------------------------------------------------------------------------------
def test_the_name_morpheus_resolves_to_the_shipped_file_next_to_the_package():
    assert resolve_parameter_file('morpheus').resolve() == SHIPPED.resolve()


def test_the_shipped_set_loads_by_name_and_by_path_to_the_same_parameters(vehicle):
    assert load_vehicle_parameters(SHIPPED) == vehicle
    assert load_vehicle_parameters(str(SHIPPED)) == vehicle
    assert vehicle.name == 'morpheus'


def test_an_unknown_parameter_set_name_is_reported():
    with pytest.raises(ConfigError, match="parameter set 'nosuchcar' not found"):
        load_vehicle_parameters('nosuchcar')


def test_a_file_of_another_schema_version_is_rejected(tmp_path):
    document = _document()
    document['schema_version'] = 2
    with pytest.raises(ConfigError, match='schema_version must be 1, got 2'):
        load_vehicle_parameters(_write(tmp_path, document))


def test_an_unknown_top_level_key_is_rejected(tmp_path):
    document = _document()
    document['plant'] = {}
    with pytest.raises(ConfigError, match='plant: unknown top-level key'):
        load_vehicle_parameters(_write(tmp_path, document))


def test_a_negative_mass_is_rejected_naming_the_key(tmp_path):
    document = _document()
    document['vehicle']['mass_hbp_kg'] = -1.0
    with pytest.raises(ConfigError, match=r'vehicle\.mass_hbp_kg: must be > 0\.0 kg'):
        load_vehicle_parameters(_write(tmp_path, document))


def test_an_unknown_key_is_rejected_naming_the_key(tmp_path):
    document = _document()
    document['vehicle']['solid_tyre']['new']['stiffness'] = 1.0
    with pytest.raises(ConfigError, match=r'vehicle\.solid_tyre\.new\.stiffness: unknown key'):
        load_vehicle_parameters(_write(tmp_path, document))


def test_a_nan_value_is_rejected_naming_the_key(tmp_path):
    document = _document()
    document['vehicle']['pneumatic_tyre']['belt_mass_kg'] = float('nan')
    with pytest.raises(ConfigError,
                       match=r'vehicle\.pneumatic_tyre\.belt_mass_kg: must be finite'):
        load_vehicle_parameters(_write(tmp_path, document))


def test_a_missing_key_is_rejected_naming_the_key(tmp_path):
    document = _document()
    del document['vehicle']['suspension']['damping_ratio']
    with pytest.raises(ConfigError, match=r'vehicle\.suspension\.damping_ratio: missing required'):
        load_vehicle_parameters(_write(tmp_path, document))


def test_wheel_units_heavier_than_the_hbp_are_rejected(tmp_path):
    document = _document()
    document['vehicle']['wheel_mass_kg'] = 400.0
    with pytest.raises(ConfigError, match=r'vehicle: wheel_mass_kg: three wheel units'):
        load_vehicle_parameters(_write(tmp_path, document))


def test_a_sidewall_softer_than_the_whole_tyre_is_rejected(tmp_path):
    document = _document()
    document['vehicle']['pneumatic_tyre']['sidewall_stiffness_n_per_m'] = 1.0e5
    with pytest.raises(ConfigError, match=r'sidewall_stiffness_n_per_m must exceed q_fz1'):
        load_vehicle_parameters(_write(tmp_path, document))


def test_a_missing_vehicle_section_is_reported(tmp_path):
    with pytest.raises(ConfigError, match='vehicle: missing required section'):
        load_vehicle_parameters(_write(tmp_path, {'schema_version': 1}))


# --- solid tyre calibration (§4.1) ------------------------------------------------------------
def _static_linear_stiffness(c1: float, c2: float, load: float) -> float:
    """Eq. (4.2): tangent of c_T2 Δz² + c_T1 Δz at the static load."""
    half = c1 / (2.0 * c2)
    return 2.0 * c2 * (-half + math.sqrt(half ** 2 + load / c2)) + c1


@pytest.mark.parametrize(('condition', 'printed_n_per_mm', 'printed_hz'),
                         [('new', 1300.0, 9.7), ('worn', 2480.0, 13.4)])
def test_the_tyre_law_reproduces_the_printed_static_stiffness_and_frequency(
        vehicle, condition, printed_n_per_mm, printed_hz):
    tyre = vehicle.solid_tyre.condition(condition)
    load = vehicle.solid_tyre.reference_wheel_load_n
    stiffness = _static_linear_stiffness(tyre.linear_stiffness_n_per_m,
                                         tyre.quadratic_stiffness_n_per_m2, load)
    # §4.1.1 prints 3–4 significant digits: 0.1 % on the stiffness, 0.05 Hz on the frequency.
    assert stiffness / 1e3 == pytest.approx(printed_n_per_mm, rel=1e-3)
    frequency = math.sqrt(stiffness / (load / GRAVITY_MPS2)) / (2.0 * math.pi)
    assert frequency == pytest.approx(printed_hz, abs=0.05)


def test_the_rolling_solid_tyre_heaves_at_8_hz_under_the_prototype_load(vehicle):
    tyre = vehicle.solid_tyre.new
    load = vehicle.solid_tyre.reference_wheel_load_n
    k_ro = tyre.roll_factor
    rolling = math.sqrt(k_ro ** 2 * tyre.linear_stiffness_n_per_m ** 2
                        + 4.0 * k_ro * tyre.quadratic_stiffness_n_per_m2 * load)
    frequency = math.sqrt(rolling / (load / GRAVITY_MPS2)) / (2.0 * math.pi)
    # §4.1.2.2 reads "8 Hz" off a spectrum; k_Ro = 0.49 (printed) gives 8.03 Hz: ±0.1 Hz.
    assert frequency == pytest.approx(8.0, abs=0.1)


@pytest.mark.parametrize('condition', ['new', 'worn'])
def test_the_roll_factor_follows_eq_4_3_from_the_stiffness_reduction(vehicle, condition):
    tyre = vehicle.solid_tyre.condition(condition)
    load = vehicle.solid_tyre.reference_wheel_load_n
    c1, c2 = tyre.linear_stiffness_n_per_m, tyre.quadratic_stiffness_n_per_m2
    c_lin = _static_linear_stiffness(c1, c2, load)
    k_red = tyre.stiffness_reduction_factor
    root = math.sqrt(4 * load ** 2 * c2 ** 2 + c_lin ** 2 * c1 ** 2 * k_red ** 2)
    k_ro = c_lin ** 2 * k_red ** 2 / (2 * load * c2 + root)
    # the YAML rounds k_c,red and k_Ro to 4 digits: agreement within 5e-4
    assert k_ro == pytest.approx(tyre.roll_factor, abs=5e-4)


def test_the_damping_is_950_ns_per_m_not_the_printed_typo(vehicle):
    # digest §1.2/§10 item 4: 0.95 Ns/m would give D ≈ 3e-5; 950 Ns/m gives D ≈ 0.025.
    mass = vehicle.solid_tyre.reference_wheel_load_n / GRAVITY_MPS2
    d_t = vehicle.solid_tyre.new.damping_n_s_per_m
    stiffness = 892.55e3   # rolling stiffness at 3440 N (previous test)
    ratio = d_t / (2.0 * math.sqrt(stiffness * mass))
    assert ratio == pytest.approx(0.027, abs=0.003)   # digest: "D ≈ 0.025", one-digit value


# --- masses, geometry (§7.3.2, §8.5) ----------------------------------------------------------
def test_the_total_mass_is_consistent_with_the_4000_n_linearisation_load(vehicle):
    # m_tot g/3 = 3921 N; the thesis linearises at the rounded 4000 N (2 % above).
    assert vehicle.static_wheel_load_n == pytest.approx(4000.0, rel=0.025)


def test_the_cg_height_lets_emc_reach_mu_0_7_at_4_5_mps2(vehicle):
    utilisation = emc_friction_utilisation(vehicle, 4.5, 0.0)
    # the front wheel (index 0) is the most unloaded at ξ = 0°; h_tot is rounded to 0.1 mm.
    assert utilisation[0] == pytest.approx(0.7, abs=1e-3)
    assert np.argmax(utilisation) == 0
    assert emc_limit_acceleration_mps2(vehicle, 0.7) == pytest.approx(4.5, abs=0.01)


def test_the_body_cg_height_gives_the_optimal_emc_support_angle_39_6_degrees(vehicle):
    # §8.6.2.1 target 39.6°; h_B is rounded to 0.1 mm (±0.01°).
    assert math.degrees(optimal_support_angle_emc_rad(vehicle)) == pytest.approx(39.6, abs=0.01)
    # the realised angle (38.8°) is 0.8° short of it, as printed
    assert math.degrees(vehicle.suspension.support_angle_rad) == pytest.approx(38.8, abs=1e-3)


def test_the_implied_wheel_unit_cg_height_is_physical(vehicle):
    # h_tot m_tot = h_B m_B + 3 m_W h_W must give a wheel-unit CG between ground and ≈ 2 r_tyre.
    h_w = ((vehicle.cg_height_total_m * vehicle.mass_total_kg
            - vehicle.cg_height_body_m * vehicle.sprung_mass_kg) / (3.0 * vehicle.wheel_mass_kg))
    assert 0.0 < h_w < 2.0 * vehicle.solid_tyre.radius_m + 0.05


def test_the_head_sits_0_6_m_above_the_subject_cg_implied_by_section_8_7_4_1(vehicle):
    # §8.7.4.1: −40 mm of CG height ≈ a drive without the 102.5 kg subject, so the subject's CG
    # is h_B + 0.04 (m_B − 102.5)/102.5 above the road; the seated head is ≈ 0.6 m above it
    # (docs/vehicle-model.md §2.7; the anthropometry is good to ≈ ±0.1 m)
    subject_mass = 102.5
    subject_cg = (vehicle.cg_height_body_m
                  + 0.04 * (vehicle.sprung_mass_kg - subject_mass) / subject_mass)
    assert subject_cg == pytest.approx(0.80, abs=0.005)
    assert vehicle.subject_height_m - subject_cg == pytest.approx(0.6, abs=0.01)
    # the stack stays physical: the HBP CG from m_tot h_tot = m_BP h_BP + m_TP h_TP above the
    # wheel axles, then the hexapod pivot (top joint plane), the HTP CG, the subject CG, the head
    hbp_cg = ((vehicle.cg_height_total_m * vehicle.mass_total_kg
               - vehicle.htp_cg_height_m * vehicle.mass_htp_kg) / vehicle.mass_hbp_kg)
    stack = [vehicle.solid_tyre.radius_m, hbp_cg, vehicle.hexapod_pivot_height_m,
             vehicle.htp_cg_height_m, subject_cg, vehicle.subject_height_m]
    assert stack == sorted(stack)
    # the HTP's mass besides the subject (plate, seat, mock-up) sits above the pivot
    cockpit_cg = ((vehicle.htp_cg_height_m * vehicle.mass_htp_kg - subject_cg * subject_mass)
                  / (vehicle.mass_htp_kg - subject_mass))
    assert vehicle.hexapod_pivot_height_m < cockpit_cg < subject_cg


def test_the_wheels_sit_on_an_equilateral_triangle_around_the_cg(vehicle):
    points = np.array(vehicle.wheel_positions_m())
    assert np.allclose(points.mean(axis=0), 0.0, atol=1e-12)
    edges = [np.linalg.norm(points[i] - points[(i + 1) % 3]) for i in range(3)]
    assert np.allclose(edges, vehicle.wheel_distance_m, rtol=1e-12)
    assert points[1, 1] > 0.0 > points[2, 1]   # wheel 2 rear-left, wheel 3 rear-right


# --- suspension (§8.2.4, §8.6.2) --------------------------------------------------------------
def test_the_suspension_spring_and_damper_follow_f0_1_hz_and_d_0_1(vehicle):
    mass = vehicle.sprung_mass_kg / 3.0
    c_s = vehicle.suspension_stiffness_n_per_m
    d_s = vehicle.suspension_damping_n_s_per_m
    assert math.sqrt(c_s / mass) / (2.0 * math.pi) == pytest.approx(1.0, rel=1e-12)   # (8.2)
    assert d_s / (4.0 * math.pi * mass * 1.0) == pytest.approx(0.1, rel=1e-12)        # (8.3)
    # spring spec §8.6.2.2: 3400 N static per wheel; ours m_B g/3 = 3333 N (2 %).
    assert mass * GRAVITY_MPS2 == pytest.approx(3400.0, rel=0.025)
    # digest §3.3 estimate with 3400 N/g: c_S ≈ 13.7 kN/m, d_S ≈ 436 Ns/m (same 2 %)
    assert c_s == pytest.approx(13.7e3, rel=0.025)
    assert d_s == pytest.approx(436.0, rel=0.025)


# --- pneumatic tyre (§6.1) --------------------------------------------------------------------
def _series_force(vehicle: VehicleParams, total_deflection: float) -> float:
    tyre = vehicle.pneumatic_tyre
    k1, k2, k3 = tyre.residual_coefficients()
    c_be = tyre.sidewall_stiffness_n_per_m

    def residual_deflection(force: float) -> float:
        return brentq(lambda x: k1 * x + k2 * x * x + k3 * x ** 3 - force, 0.0, 1.0)

    return brentq(lambda f: f / c_be + residual_deflection(f) - total_deflection, 0.0, 1e5)


@pytest.mark.parametrize('deflection_m', [0.005, 0.0178, 0.03])
def test_sidewall_and_residual_spring_in_series_reproduce_the_mf_tyre_law(vehicle, deflection_m):
    tyre = vehicle.pneumatic_tyre
    rho = deflection_m / tyre.unloaded_radius_m
    expected = (tyre.q_fz1 * rho + tyre.q_fz2 * rho ** 2) * tyre.nominal_load_n
    # third-order series inversion (6.6–6.8 with the factor 2 in k3): error is O(ρ⁴), < 0.1 %
    # up to 1.5 F0; without the factor 2 it would be 0.4 % at F0 (docs §2.5).
    assert _series_force(vehicle, deflection_m) == pytest.approx(expected, rel=1e-3)


def test_the_pneumatic_tyre_has_the_mf_vertical_stiffness_at_the_nominal_load(vehicle):
    tyre = vehicle.pneumatic_tyre
    # C_z = F0/r0 sqrt(q_Fz1² + 4 q_Fz2) = VERTICAL_STIFFNESS of the MF-Tyre example (209651 N/m)
    c_z = tyre.nominal_load_n / tyre.unloaded_radius_m * math.sqrt(
        tyre.q_fz1 ** 2 + 4.0 * tyre.q_fz2)
    assert c_z == pytest.approx(209651.0, rel=1e-4)   # q_Fz1 rounded to 5 digits
