"""Tests of the step-bar identification (diss. §4.1.2, App. A.4) on simulated runs."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest
import scipy.signal

from wmds_control import cli_control
from wmds_control.core.identification import (
    IdentificationError,
    damping_from_envelope,
    hilbert_envelope,
    identify_step_response,
    natural_frequency,
    synchronise_trials,
)
from wmds_control.core.synthesis import SynthesisConfig, plant_model
from wmds_sim.core.params import GRAVITY_MPS2, load_vehicle_parameters

RATE = 1000.0


def _bar_response(f0_hz: float, damping: float, *, duration_s: float = 6.0, speed_mps: float = 2.0,
                  noise: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Base-excited 2nd-order body crossing a 6 mm × 50 mm bar (§4.1.2.1) at ``speed_mps``.

    At 2 m/s the bar lasts 46 ms: the first null of its spectrum (≈ 22 Hz) lies above the
    modes, so the spectral peak is the mode's (at 0.5 m/s a null near 11 Hz would pull it).

    The tyre (r = 150 mm) envelopes the bar edges over √(2 r h) ≈ 42 mm, modelled as
    raised-cosine ramps; a sharp step would put a damper impulse into the 4–12 Hz band.
    """
    omega = 2 * math.pi * f0_hz
    t = np.arange(0.0, duration_s, 1.0 / RATE)
    x = (t - 1.0) * speed_mps
    ramp = math.sqrt(2 * 0.150 * 0.006)
    rise = np.clip(x / ramp, 0.0, 1.0)
    fall = np.clip((x - 0.050) / ramp, 0.0, 1.0)
    road = 0.006 * 0.5 * ((1 - np.cos(np.pi * rise)) - (1 - np.cos(np.pi * fall)))
    body = scipy.signal.lti([2 * damping * omega, omega**2], [1.0, 2 * damping * omega, omega**2])
    _, z, _ = scipy.signal.lsim(body, road, t)
    accel = np.gradient(np.gradient(z, t), t)
    if noise:
        accel = accel + np.random.default_rng(seed).normal(0.0, noise, t.size)
    return t, accel


@pytest.mark.parametrize(('f0_hz', 'damping'), [(8.0, 0.025), (9.7, 0.04), (6.0, 0.015)])
def test_identification_recovers_frequency_and_damping_of_a_second_order_run(f0_hz, damping):
    t, accel = _bar_response(f0_hz, damping, noise=0.005)
    result = identify_step_response(t, accel, band_hz=(f0_hz - 4.0, f0_hz + 4.0))
    # Brief: within 5 %.
    assert result.natural_frequency_hz == pytest.approx(f0_hz, rel=0.05)
    assert result.damping_ratio == pytest.approx(damping, rel=0.05)


def test_identification_of_the_linear_heave_model_recovers_its_mode():
    # Tyre-sprung, hexapod locked: G_DB of eq. 7.19 (wmds_sim.core.linear, morpheus set).
    vehicle = load_vehicle_parameters('morpheus')
    plant = plant_model(SynthesisConfig(), system='tyre_sprung', tyre='solid', dof='heave')
    poles = plant.db.poles
    pole = poles[np.argmax(poles.imag)]
    f0, damping = abs(pole) / (2 * math.pi), -pole.real / abs(pole)
    t = np.arange(0.0, 6.0, 1.0 / RATE)
    x = (t - 1.0) * 2.0
    ramp = math.sqrt(2 * 0.150 * 0.006)   # tyre enveloping, as in _bar_response
    road = 0.003 * ((1 - np.cos(np.pi * np.clip(x / ramp, 0, 1)))
                    - (1 - np.cos(np.pi * np.clip((x - 0.05) / ramp, 0, 1))))
    # G_DB/s² maps the road to body displacement; differentiate twice for z̈ as the IMU sees it.
    displacement = scipy.signal.lti(plant.db.num, np.polymul(plant.db.den, [1.0, 0.0, 0.0]))
    _, z, _ = scipy.signal.lsim(displacement, road, t)
    accel = np.gradient(np.gradient(z, t), t)
    result = identify_step_response(
        t, accel, mass_per_wheel_kg=(vehicle.mass_hbp_kg + vehicle.mass_htp_kg) / 3.0)
    assert result.natural_frequency_hz == pytest.approx(f0, rel=0.05)
    assert result.damping_ratio == pytest.approx(damping, rel=0.05)
    # eq. 4.5: d_T = 2 (m/3) D ω0 recovers the model's tyre damping (same 5 %).
    assert result.tyre_damping_n_s_per_m == pytest.approx(
        vehicle.solid_tyre.new.damping_n_s_per_m, rel=0.05)


def test_averaging_synchronised_trials_recovers_the_mode_from_noisy_jittered_runs():
    rng = np.random.default_rng(4)
    _, clean = _bar_response(8.0, 0.025)
    # Ten runs with road noise; the nominal crossing times are off by up to ±0.1 s, so only the
    # synchronisation on the peak |z̈| (§4.1.2.1) aligns them.
    jitter = rng.uniform(-0.1, 0.1, 10)
    runs = [np.roll(clean, round(j * RATE)) + rng.normal(0.0, 0.5, clean.size) for j in jitter]
    record = np.concatenate(runs)
    time = np.arange(record.size) / RATE
    crossings = [1.0 + 6.0 * k for k in range(10)]
    trials = synchronise_trials(time, record, crossings, before_s=0.5, after_s=4.5)
    pooled = identify_step_response(np.arange(trials.shape[1]) / RATE, trials)
    assert pooled.trials == 10
    # Brief: within 5 %.
    assert pooled.natural_frequency_hz == pytest.approx(8.0, rel=0.05)
    assert pooled.damping_ratio == pytest.approx(0.025, rel=0.05)


def test_hilbert_envelope_of_a_decaying_sine_follows_its_exponential():
    t = np.arange(0.0, 8.0, 1.0 / RATE)
    onset = 0.5 * (1 - np.cos(np.pi * np.clip(t / 0.25, 0.0, 1.0)))   # smooth start
    signal = onset * np.exp(-1.2 * t) * np.sin(2 * math.pi * 8.0 * t)
    _, envelope = hilbert_envelope(signal, RATE)
    # The 4–12 Hz cut leaves a little Gibbs ripple of the onset: 2 %.
    assert envelope[2000] == pytest.approx(math.exp(-1.2 * 2.0), rel=0.02)
    decay, r_squared = damping_from_envelope(envelope, RATE, start_index=1000, stop_index=3000)
    assert decay == pytest.approx(1.2, rel=0.02)
    assert r_squared > 0.9


def test_natural_frequency_on_the_band_edge_is_refused():
    t, accel = _bar_response(8.0, 0.025)
    with pytest.raises(IdentificationError, match=r'spectral peak lies on the edge of band_hz'):
        natural_frequency(accel, RATE, band_hz=(9.0, 20.0))


def test_non_uniform_time_is_refused():
    t = np.cumsum(np.full(200, 1e-3))
    t[100:] += 0.01
    with pytest.raises(IdentificationError, match=r'time_s must be uniformly spaced'):
        identify_step_response(t, np.zeros(200))


def test_a_too_short_record_is_refused():
    with pytest.raises(IdentificationError, match=r'matching 1-D arrays of >= 64 samples'):
        identify_step_response(np.arange(10) * 1e-3, np.zeros(10))


def _write_imu_bag(path, t, accel):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    imu_type = store.types['sensor_msgs/msg/Imu']
    header_type = store.types['std_msgs/msg/Header']
    time_type = store.types['builtin_interfaces/msg/Time']
    quaternion = store.types['geometry_msgs/msg/Quaternion']
    vector = store.types['geometry_msgs/msg/Vector3']
    covariance = np.zeros(9)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection('/imu/subject', imu_type.__msgtype__, typestore=store)
        for stamp, value in zip(t, accel, strict=True):
            sec = int(stamp)
            message = imu_type(
                header=header_type(
                    stamp=time_type(sec=sec, nanosec=round((stamp - sec) * 1e9)),
                    frame_id='subject_link'),
                orientation=quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=covariance,
                angular_velocity=vector(x=0.0, y=0.0, z=0.0),
                angular_velocity_covariance=covariance,
                linear_acceleration=vector(x=0.0, y=0.0, z=GRAVITY_MPS2 + value),
                linear_acceleration_covariance=covariance)
            writer.write(connection, int(stamp * 1e9),
                         store.serialize_cdr(message, imu_type.__msgtype__))


def test_identify_command_reads_a_bag_and_reports_the_mode(tmp_path, capsys):
    pytest.importorskip('rosbags')
    t, accel = _bar_response(8.0, 0.025, duration_s=5.0)
    bag = tmp_path / 'step_bar'
    _write_imu_bag(bag, t + 100.0, accel)
    parser = argparse.ArgumentParser()
    cli_control.register(parser.add_subparsers())
    args = parser.parse_args(['identify', str(bag), '--json'])
    assert args.func(args) == 0
    import json
    report = json.loads(capsys.readouterr().out)
    # Same 5 % as the array tests (the bag adds only float64 round-trips).
    assert report['natural_frequency_hz'] == pytest.approx(8.0, rel=0.05)
    assert report['damping_ratio'] == pytest.approx(0.025, rel=0.05)


def test_identify_command_names_the_missing_topic(tmp_path, capsys):
    pytest.importorskip('rosbags')
    t, accel = _bar_response(8.0, 0.025, duration_s=1.0)
    bag = tmp_path / 'step_bar'
    _write_imu_bag(bag, t, accel)
    parser = argparse.ArgumentParser()
    cli_control.register(parser.add_subparsers())
    args = parser.parse_args(['identify', str(bag), '--topic', 'imu/base'])
    assert args.func(args) == 1
    assert "ERROR: " in (out := capsys.readouterr().out)
    assert "no topic 'imu/base'; topics are imu/subject" in out
