"""Discrete-time hexapod vertical-dynamics controller (diss. ch. 7.2, 7.4, §8.2.3).

Per controlled DoF (heave, roll, pitch) one of four modes runs at the controller rate:

``off``
    The hexapod follows the tilt-coordination set-point only (heave neutral).
``clc``
    Closed-loop compensation of the subject acceleration (Fig. 7-4 / 7-13). The acceleration
    set-point is the pre-filtered tilt command plus the washout (eq. 7.36), summed *before* the
    compensator so that the loop does not reject it; the compensator ``C(s) = K(s)/s²`` turns the
    acceleration error into the pose set-point.
``olc``
    Open-loop compensation of the measured bottom-plate motion (Fig. 7-5): heave
    ``z_set = -∬ z̈_BP``, angles ``q_set = -∫ q̇_BP``, both with the washout poles so that the
    integrals do not drift, plus the tilt command.
``preview``
    ``clc`` plus a feed-forward of the road heights a little ahead of each wheel through the
    inverse disturbance path ``G_DB/G_MRB``, with an optional white-noise sensor model.

All linear blocks are discretised once at construction with a named method (compensator:
``'bilinear'`` with prewarp at its pole frequency, or ``'zoh'``; filters: bilinear second-order
sections); ``step`` does float arithmetic on small preallocated arrays. The pose set-point passes
a position/velocity/acceleration limiter built from the hexapod limits. Two mechanisms keep
the closed loop stable when a limit acts (docs/control.md §2.1):

* conditioned anti-windup (Hanus 1987; bilinear compensators, which have a direct feed-through):
  where the target lies outside the limiter's one-step reach, the compensator input of that
  step is changed so that its output is the reachable target, so the compensator state is
  always that of the applied set-point (with ``'zoh'``: observer-based anti-windup, Åström &
  Rundqwist 1989, fed the limiter output);
* an acceleration-demand governor: a shadow copy of the compensator on the unscaled feedback
  error estimates the full-gain acceleration demand; while its envelope exceeds
  ``governor_margin`` × the acceleration limit, the feedback (not the tilt command) is scaled
  down, so the loop sees a lower gain instead of the limiter's phase lag (the linear designs
  are stable for every gain from 0.05 to 1.9), and recovers its full gain on
  ``governor_release_s``.

A :class:`SafetySupervisor`
ramps the set-point to neutral within the limits when the inputs go stale or stay invalid.

The sign conventions are those of ``wmds_msgs``: ISO 8855 angles (roll right side down, pitch
nose down positive), z up; the pose vector is ``(x, y, z, roll, pitch, yaw)`` of the HTP
relative to its neutral pose.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from wmds_sim.core.hexapod import hexapod_limits
from wmds_sim.core.linear import excitation_pattern
from wmds_sim.core.params import GRAVITY_MPS2
from wmds_sim.core.resources import package_path
from wmds_sim.core.schema import ConfigError, load_yaml, param

from .lti import (
    DiscreteSOS,
    DiscreteStateSpace,
    TransferFunction,
    c2d_sos,
    c2d_state_space,
)

__all__ = [
    'controller_for_plant',
    'limits_for_plant',
    'parameter_file_for',
    'MODE_CLC',
    'MODE_OFF',
    'MODE_OLC',
    'MODE_PREVIEW',
    'MODE_SAFE',
    'ControllerInputs',
    'DofParameters',
    'FEEDBACK_INPUTS',
    'FeedbackModel',
    'HexapodCommand',
    'HexapodController',
    'HexapodControllerConfig',
    'HexapodControllerError',
    'HexapodLimits',
    'SafetySupervisor',
    'default_parameter_file',
    'load_controller_parameters',
]

MODE_OFF, MODE_CLC, MODE_OLC, MODE_PREVIEW, MODE_SAFE = 0, 1, 2, 3, 4
MODES = {'off': MODE_OFF, 'clc': MODE_CLC, 'olc': MODE_OLC, 'preview': MODE_PREVIEW}
DOFS = ('heave', 'roll', 'pitch')
_POSE_INDEX = {'heave': 2, 'roll': 3, 'pitch': 4}
PARAMETER_FORMAT = 'wmds_hexapod_controller_parameters/1'
DEFAULT_PARAMETER_FILE = 'hexapod_controller_params.yaml'
"""The shipped design of the tyre-sprung solid-tyre system (``wmds_control/config/``)."""


def default_parameter_file(system: str = 'tyre_sprung', tyre: str = 'solid') -> Path:
    """The shipped design for the vibration system ``system`` with ``tyre``.

    ``hexapod_controller_params.yaml`` (tyre-sprung, solid: the prototype) or
    ``hexapod_controller_params_<system>_<tyre>.yaml``, each written by ``wmds design-controller``
    from the ``hexapod_controller_synthesis*.yaml`` beside it; installed share directory, else
    the source tree.
    """
    if system not in ('tyre_sprung', 'suspension') or tyre not in ('solid', 'pneumatic'):
        msg = (f"no shipped design for system {system!r} with tyre {tyre!r}; systems are "
               f"tyre_sprung, suspension, tyres solid, pneumatic")
        raise HexapodControllerError(msg)
    name = (DEFAULT_PARAMETER_FILE if (system, tyre) == ('tyre_sprung', 'solid')
            else f'hexapod_controller_params_{system}_{tyre}.yaml')
    return package_path('wmds_control', 'config', name)


ROAD_PATTERN_WEIGHTS = {dof: tuple(float(v) for v in p / float(p @ p))
                        for dof, p in ((d, excitation_pattern(d)) for d in DOFS)}
"""Least-squares DoF coordinate ``u = w·(z1, z2, z3)`` of the isolated excitation patterns of
``wmds_sim.core.linear`` (the road coordinate the preview inverse model expects)."""


class HexapodControllerError(ValueError):
    """Invalid controller parameters, limits or inputs of the wrong shape."""


@dataclass(frozen=True, kw_only=True)
class HexapodControllerConfig:
    """YAML section ``hexapod_controller``."""

    mode_heave: str = param('clc', choices=tuple(MODES), doc='mode of the heave DoF',
                            source='diss. §7.2')
    mode_roll: str = param('clc', choices=tuple(MODES), doc='mode of the roll DoF',
                           source='diss. §7.2')
    mode_pitch: str = param('clc', choices=tuple(MODES), doc='mode of the pitch DoF',
                            source='diss. §7.2')
    rate_hz: float = param(1000.0, unit='Hz', gt=0.0, doc='controller rate',
                           source='docs/control.md (hexapod sample rate n.g.)')
    parameter_file: str = param(
        '', doc="compensator parameter file of 'wmds design-controller' ('' = the shipped design "
                "of the plant's vertical model and tyre)",
        source='wmds_control/config/hexapod_controller_params*.yaml')
    discretisation: str = param('bilinear', choices=('bilinear', 'zoh'),
                                doc='discretisation of the compensator (bilinear = prewarped '
                                    'at its pole)', source='docs/control.md')
    anti_windup: bool = param(
        True, doc="anti-windup of the compensator: conditioned (Hanus 1987) with 'bilinear', "
                  "observer-based (Åström & Rundqwist 1989) with 'zoh'",
        source='docs/control.md §2.1')
    anti_windup_hz: float = param(50.0, unit='Hz', gt=0.0,
                                  doc="observer pole of the anti-windup correction ('zoh')",
                                  source='docs/control.md')
    washout_k: float = param(0.1, gt=0.0, doc='k_WO of eq. 7.36', source='diss. §7.4.5')
    perception_threshold_heave_mps2: float = param(
        0.2, unit='m/s^2', gt=0.0, doc='a_PT for the heave washout', source='diss. §2.4.3')
    perception_threshold_rotation_radps2: float = param(
        math.radians(6.0), unit='rad/s^2', gt=0.0, doc='a_PT for the angle washouts',
        source='diss. §2.4.3 (6 °/s²)')
    governor: bool = param(
        True, doc='acceleration-demand governor: scale the feedback so that the compensator '
                  'asks for no more than governor_margin of the hexapod acceleration limit',
        source='docs/control.md §2.1 (saturation-induced limit cycle of roll/pitch CLC)')
    governor_margin: float = param(
        0.8, gt=0.0, le=1.0, doc='share of the acceleration limit the governed demand may use',
        source='docs/control.md §2.1')
    governor_attack_s: float = param(
        0.005, unit='s', gt=0.0, doc='time constant with which the loop gain is lowered',
        source='docs/control.md §2.1 (1/20 of the 10 Hz crossover period)')
    governor_release_s: float = param(
        0.5, unit='s', gt=0.0, doc='decay time of the demand envelope (gain recovery)',
        source='docs/control.md §2.1 (≈ 5 periods of the 9.6 Hz roll mode)')
    tilt_extrapolation_max_s: float = param(
        0.02, unit='s', ge=0.0,
        doc='clc/preview: the tilt command between its samples is extrapolated with its rate '
            '(first-order hold) for at most this long (0 = hold the sample)',
        source='docs/control.md §2.1 (motion/tilt arrives every 10 ms; 2 periods)')
    rate_derivative_cutoff_hz: float = param(
        100.0, unit='Hz', gt=0.0, doc='corner of the filtered differentiator rate → ang. acc.',
        source='docs/control.md')
    stale_timeout_s: float = param(0.05, unit='s', gt=0.0,
                                   doc='no valid input for this long → safe ramp',
                                   source='docs/control.md (50 periods at 1 kHz)')
    recovery_time_s: float = param(0.5, unit='s', ge=0.0,
                                   doc='valid input needed before leaving the safe state',
                                   source='docs/control.md')
    preview_highpass_hz: float = param(0.2, unit='Hz', gt=0.0,
                                       doc='high-pass on the previewed road (stroke economy)',
                                       source='docs/control.md (below the 0.5 Hz band)')
    preview_noise_std_m: float = param(0.0, unit='m', ge=0.0,
                                       doc='white noise added to each previewed height',
                                       source='sensor model, docs/control.md')
    preview_seed: int = param(0, ge=0, doc='seed of the preview noise generator')
    gravity_mps2: float = param(GRAVITY_MPS2, unit='m/s^2', gt=0.0,
                                doc='gravity (on hardware: the local value)',
                                source='wmds_sim.core.params.GRAVITY_MPS2 (dissertation)')

    def __post_init__(self) -> None:
        if self.rate_derivative_cutoff_hz >= self.rate_hz / 2.0:
            msg = (f'rate_derivative_cutoff_hz must be below the Nyquist frequency '
                   f'{self.rate_hz / 2.0!r} Hz, got {self.rate_derivative_cutoff_hz!r} Hz')
            raise ConfigError(msg)

    def mode(self, dof: str) -> str:
        return getattr(self, f'mode_{dof}')


@dataclass(frozen=True)
class HexapodLimits:
    """Stroke, velocity and acceleration limits of heave (m), roll and pitch (rad), each ±."""

    stroke: tuple[float, float, float]
    velocity: tuple[float, float, float]
    acceleration: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name in ('stroke', 'velocity', 'acceleration'):
            values = getattr(self, name)
            if len(values) != 3 or not all(math.isfinite(v) and v > 0.0 for v in values):
                msg = (f'limits.{name} must be three finite values > 0 '
                       f'(heave m, roll rad, pitch rad based), got {values!r}')
                raise HexapodControllerError(msg)


class ControllerInputs(NamedTuple):
    """One sample of the controller inputs (SI units, wmds_msgs frames)."""

    stamp_s: float
    valid: bool
    subject_specific_force: Sequence[float]   # HTP IMU, m/s², (x, y, z) incl. gravity
    subject_angular_rate: Sequence[float]     # HTP IMU, rad/s, (x, y, z)
    base_specific_force: Sequence[float]      # HBP IMU, m/s²
    base_angular_rate: Sequence[float]        # HBP IMU, rad/s
    tilt: Sequence[float]                     # roll, pitch (rad), roll rate, pitch rate (rad/s)
    hexapod_pose: Sequence[float]             # actual (x, y, z, roll, pitch, yaw), m / rad
    hexapod_velocity: Sequence[float]         # actual, m/s / rad/s
    preview_heights: Sequence[float] | None = None  # road under wheels 1..3 at t + look-ahead


class HexapodCommand(NamedTuple):
    """Pose set-point with commanded accelerations and per-DoF modes (HexapodSetpoint.msg)."""

    pose: tuple[float, ...]           # x, y, z (m), roll, pitch, yaw (rad)
    acceleration: tuple[float, ...]   # m/s², rad/s², same order
    mode: tuple[int, int, int]        # MODE_* for heave, roll, pitch
    safety_state: str


@dataclass(frozen=True)
class DofParameters:
    """Continuous designs of one DoF as written by the synthesis tool."""

    position_num: tuple[float, ...]
    position_den: tuple[float, ...]
    pole_frequency_hz: float
    prefilter_feedback_num: tuple[float, ...]
    prefilter_feedback_den: tuple[float, ...]
    prefilter_feedthrough_num: tuple[float, ...] = ()
    prefilter_feedthrough_den: tuple[float, ...] = ()
    prefilter_delay_s: float = 0.0
    prefilter_prewarp_hz: float | None = None
    preview_inverse_num: tuple[float, ...] = (0.0,)
    preview_inverse_den: tuple[float, ...] = (1.0,)
    preview_lookahead_s: float = 0.0

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], where: str) -> DofParameters:
        try:
            prefilter = mapping['prefilter']
            preview = mapping.get('preview', {})
            values = cls(
                position_num=tuple(float(v) for v in mapping['position_num']),
                position_den=tuple(float(v) for v in mapping['position_den']),
                pole_frequency_hz=float(mapping['pole_frequency_hz']),
                prefilter_feedback_num=tuple(float(v) for v in prefilter['feedback_num']),
                prefilter_feedback_den=tuple(float(v) for v in prefilter['feedback_den']),
                prefilter_feedthrough_num=tuple(
                    float(v) for v in prefilter.get('feedthrough_num', ())),
                prefilter_feedthrough_den=tuple(
                    float(v) for v in prefilter.get('feedthrough_den', ())),
                prefilter_delay_s=float(prefilter.get('delay_s', 0.0)),
                prefilter_prewarp_hz=(float(prefilter['prewarp_hz'])
                                      if 'prewarp_hz' in prefilter else None),
                preview_inverse_num=tuple(float(v) for v in preview.get('inverse_num', (0.0,))),
                preview_inverse_den=tuple(float(v) for v in preview.get('inverse_den', (1.0,))),
                preview_lookahead_s=float(preview.get('lookahead_s', 0.0)),
            )
        except KeyError as err:
            msg = f'{where}: missing key {err.args[0]!r}'
            raise HexapodControllerError(msg) from None
        except (TypeError, ValueError) as err:
            msg = f'{where}: {err}'
            raise HexapodControllerError(msg) from None
        return values


def limits_for_plant(plant: Any) -> HexapodLimits:
    """The heave/roll/pitch limits the controller works with: those the plant's hexapod enforces.

    ``plant`` is a ``wmds_sim.core.plant.PlantConfig``.
    """
    return HexapodLimits(**hexapod_limits(plant.hexapod)._asdict())


def parameter_file_for(config: HexapodControllerConfig, plant: Any) -> Path:
    """``config.parameter_file`` if set, else the design shipped for the plant's system and tyre."""
    if config.parameter_file:
        return Path(config.parameter_file)
    return default_parameter_file(plant.vertical.model, plant.vertical.tyre)


def controller_for_plant(config: HexapodControllerConfig, plant: Any) -> HexapodController:
    """The controller the graph and the offline engine run for ``plant`` (a PlantConfig)."""
    return HexapodController(config, limits_for_plant(plant),
                             load_controller_parameters(parameter_file_for(config, plant)))


def load_controller_parameters(path: str | Path) -> dict[str, DofParameters]:
    """Read the parameter file written by ``wmds design-controller``."""
    document = load_yaml(path)
    if document.get('format') != PARAMETER_FORMAT:
        msg = (f'{path}: format must be {PARAMETER_FORMAT!r}, got '
               f'{document.get("format")!r}')
        raise HexapodControllerError(msg)
    dofs = document.get('dofs')
    if not isinstance(dofs, Mapping):
        msg = f'{path}: dofs must be a mapping of heave, roll, pitch'
        raise HexapodControllerError(msg)
    missing = [dof for dof in DOFS if dof not in dofs]
    if missing:
        msg = f'{path}: dofs.{missing[0]} is missing'
        raise HexapodControllerError(msg)
    return {dof: DofParameters.from_mapping(dofs[dof], f'{path}: dofs.{dof}') for dof in DOFS}


class _Limiter:
    """Second-order set-point limiter: stroke ±q_max, |v| ≤ v_max, |a| ≤ a_max.

    Follows a target exactly whenever one step with |Δv| ≤ a_max·dt reaches it; otherwise it
    moves along the (discrete) braking curve ``v ≈ v_target + sign(e)·√(2 a_max |e|)`` relative
    to the (velocity-limited) target motion, so a step is approached time-optimally, and it
    brakes early enough to stop at the stroke ends. The only overshoot is the quantisation of
    the braking curve to whole steps: about 10 a_max·dt² at most (1.3e-5 rad at 1 kHz and
    100 °/s², measured over 0.01-0.2 rad steps), taken back by the exact final steps.
    """

    def __init__(self, stroke: float, velocity: float, acceleration: float):
        self.q_max, self.v_max, self.a_max = stroke, velocity, acceleration
        self.reset()

    def reset(self) -> None:
        self.q = self.v = self.a = 0.0
        self._target = 0.0
        self.acceleration_limited = False

    def step(self, target: float, dt: float) -> float:
        q, v, a_max, v_max = self.q, self.v, self.a_max, self.v_max
        target = min(max(target, -self.q_max), self.q_max)
        v_target = min(max((target - self._target) / dt, -v_max), v_max)
        self._target = target
        error = target - q
        v_exact = error / dt
        if abs(v_exact - v) <= a_max * dt and abs(v_exact) <= v_max:
            v_des = v_exact
        else:
            # Discrete braking curve: with v updated before q, stopping from speed v over
            # n steps covers (n + 1)·v/2·dt, hence v = √((a dt/2)² + 2a|e|) − a dt/2.
            half = 0.5 * a_max * dt
            brake = math.sqrt(half * half + 2.0 * a_max * abs(error)) - half
            v_des = v_target + math.copysign(brake, error)
        v_up = min(v_max, math.sqrt(2.0 * a_max * max(self.q_max - q, 0.0)))
        v_lo = -min(v_max, math.sqrt(2.0 * a_max * max(self.q_max + q, 0.0)))
        v_des = min(max(v_des, v_lo), v_up)
        dv = min(max(v_des - v, -a_max * dt), a_max * dt)
        self.acceleration_limited = dv != v_des - v
        v_new = v + dv
        q_new = q + v_new * dt
        if q_new > self.q_max or q_new < -self.q_max:
            q_new = min(max(q_new, -self.q_max), self.q_max)
            v_new = (q_new - q) / dt
        self.a = (v_new - v) / dt
        self.q, self.v = q_new, v_new
        return q_new

    def feasible(self, dt: float) -> tuple[float, float]:
        """Interval of next positions the limiter reaches exactly in one step of ``dt``."""
        q, v, a_max, v_max = self.q, self.v, self.a_max, self.v_max
        v_up = min(v_max, math.sqrt(2.0 * a_max * max(self.q_max - q, 0.0)), v + a_max * dt)
        v_lo = max(-v_max, -math.sqrt(2.0 * a_max * max(self.q_max + q, 0.0)), v - a_max * dt)
        if v_lo > v_up:   # outside the braking envelope (only after a reset): brake hardest
            v_lo = v_up = min(max(0.0, v - a_max * dt), v + a_max * dt)
        shrink = 1e-9 * max(abs(v_up), abs(v_lo), 1e-12)   # keep the exact path of step()
        return (max(q + (v_lo + shrink) * dt, -self.q_max),
                min(q + (v_up - shrink) * dt, self.q_max))

    def stopping_point(self) -> float:
        """Where the set-point comes to rest when braking at a_max now."""
        return self.q + self.v * abs(self.v) / (2.0 * self.a_max)


class SafetySupervisor:
    """Watches input validity and staleness; decides when to ramp to neutral.

    States: ``'ok'``; ``'invalid'`` (the last sample was invalid, the command is held);
    ``'stale'`` (no valid new sample for ``stale_timeout_s``: ramping to neutral);
    ``'recovering'`` (valid again, waiting ``recovery_time_s`` before control resumes).
    """

    def __init__(self, stale_timeout_s: float, recovery_time_s: float):
        self.stale_timeout_s = stale_timeout_s
        self.recovery_time_s = recovery_time_s
        self.reset()

    def reset(self) -> None:
        self.clock_s = 0.0
        self.last_valid_clock_s = 0.0
        self.last_stamp_s = -math.inf
        self.valid_since_s: float | None = 0.0
        self.state = 'ok'
        self.invalid_samples = 0
        self.safe_entries = 0
        self.reason = ''

    def update(self, stamp_s: float, valid: bool, dt_s: float) -> str:
        """Advance by ``dt_s`` with a sample of ``stamp_s``/``valid``; returns the state."""
        self.clock_s += dt_s
        fresh = valid and math.isfinite(stamp_s) and stamp_s > self.last_stamp_s
        if fresh:
            self.last_stamp_s = stamp_s
            self.last_valid_clock_s = self.clock_s
            if self.valid_since_s is None:
                self.valid_since_s = self.clock_s
        else:
            if not valid:
                self.invalid_samples += 1
                self.reason = 'invalid input'
            elif stamp_s <= self.last_stamp_s:
                self.reason = 'no new input'
            self.valid_since_s = None
        age = self.clock_s - self.last_valid_clock_s
        if self.state in ('stale', 'recovering'):
            if self.valid_since_s is not None and \
                    self.clock_s - self.valid_since_s >= self.recovery_time_s:
                self.state = 'ok'
                self.reason = ''
            elif self.valid_since_s is not None:
                self.state = 'recovering'
            else:
                self.state = 'stale'
        elif age > self.stale_timeout_s:
            self.state = 'stale'
            self.safe_entries += 1
        elif not fresh:
            self.state = 'invalid' if not valid else 'ok'
        else:
            self.state = 'ok'
        return self.state

    @property
    def safe(self) -> bool:
        return self.state in ('stale', 'recovering')

    def diagnostics(self) -> dict[str, Any]:
        return {'state': self.state, 'reason': self.reason,
                'input_age_s': self.clock_s - self.last_valid_clock_s,
                'invalid_samples': self.invalid_samples, 'safe_entries': self.safe_entries}


def _sos(tf: TransferFunction, rate_hz: float, prewarp_hz: float | None = None) -> DiscreteSOS:
    if prewarp_hz is not None and not 0.0 < prewarp_hz < rate_hz / 2.0:
        prewarp_hz = None
    return DiscreteSOS(c2d_sos(tf, rate_hz, method='bilinear', prewarp_frequency_hz=prewarp_hz))


class _DelayLine:
    def __init__(self, samples: int):
        self._buffer = [0.0] * max(samples, 0)
        self._index = 0

    def reset(self) -> None:
        self._buffer = [0.0] * len(self._buffer)

    def step(self, value: float) -> float:
        if not self._buffer:
            return value
        out = self._buffer[self._index]
        self._buffer[self._index] = value
        self._index = (self._index + 1) % len(self._buffer)
        return out


class _DofChannel:
    """All discrete blocks of one DoF."""

    def __init__(self, dof: str, mode: str, parameters: DofParameters,
                 config: HexapodControllerConfig, stroke: float):
        self.dof = dof
        self.mode = mode
        rate = config.rate_hz
        position = TransferFunction(parameters.position_num, parameters.position_den)
        prewarp = parameters.pole_frequency_hz if config.discretisation == 'bilinear' else None
        if prewarp is not None and not prewarp < rate / 2.0:
            prewarp = None
        self.compensator = DiscreteStateSpace(
            c2d_state_space(position, rate, method=config.discretisation,
                            prewarp_frequency_hz=prewarp),
            sample_rate_hz=rate,
            anti_windup_hz=config.anti_windup_hz if config.anti_windup else None)
        self.prefilter_feedback = _sos(TransferFunction(parameters.prefilter_feedback_num,
                                                        parameters.prefilter_feedback_den), rate,
                                       parameters.prefilter_prewarp_hz)
        self.prefilter_feedthrough = None
        if parameters.prefilter_feedthrough_num:
            self.prefilter_feedthrough = _sos(
                TransferFunction(parameters.prefilter_feedthrough_num,
                                 parameters.prefilter_feedthrough_den), rate)
        self.prefilter_delay = _DelayLine(round(parameters.prefilter_delay_s * rate))
        threshold = (config.perception_threshold_heave_mps2 if dof == 'heave'
                     else config.perception_threshold_rotation_radps2)
        # eq. 7.36: ω_WO² = k_WO·a_PT / q_max.
        self.omega_wo = math.sqrt(config.washout_k * threshold / stroke)
        w = self.omega_wo
        self.derivative = _sos(TransferFunction(
            [1.0, 0.0], [1.0 / (2.0 * math.pi * config.rate_derivative_cutoff_hz), 1.0]), rate)
        if dof == 'heave':
            olc = TransferFunction([1.0], [1.0, 2.0 * w, w * w])   # washed-out ∬
        else:
            olc = TransferFunction([1.0], [1.0, w])                # washed-out ∫
        self.olc = _sos(olc, rate)
        inverse = TransferFunction(parameters.preview_inverse_num,
                                   parameters.preview_inverse_den)
        w_hp = 2.0 * math.pi * config.preview_highpass_hz
        high_pass = TransferFunction([1.0, 0.0, 0.0], [1.0, math.sqrt(2.0) * w_hp, w_hp**2])
        self.preview = _sos(inverse * high_pass, rate)
        self.preview_weights = ROAD_PATTERN_WEIGHTS[dof]
        self.error = 0.0
        self.feed_forward = 0.0
        # Acceleration-demand governor (docs/control.md §2.1): loop gain on the feedback error,
        # envelope of the full-gain acceleration demand, last two compensator outputs.
        self.governor = config.governor and mode in ('clc', 'preview')
        self.governor_margin = config.governor_margin
        self.governor_attack = 1.0 - math.exp(-1.0 / (rate * config.governor_attack_s))
        self.governor_decay = math.exp(-1.0 / (rate * config.governor_release_s))
        self.gain = 1.0
        self.envelope = 0.0
        self.output_history = [0.0, 0.0]
        # The full-gain demand comes from a shadow copy of the compensator fed with the
        # unscaled feedback error (no anti-windup): dividing the governed output by the gain
        # instead lets the estimate run away as the gain falls.
        self.shadow = DiscreteStateSpace(
            c2d_state_space(position, rate, method=config.discretisation,
                            prewarp_frequency_hz=prewarp), sample_rate_hz=rate)

    def govern(self, feedback_error: float, dt_s: float, acceleration_limit: float) -> None:
        """Update the loop gain from this step's unscaled feedback error."""
        if not self.governor:
            return
        output = self.shadow.step(feedback_error)
        y1, y2 = self.output_history
        self.output_history = [output, y1]
        demand = abs(output - 2.0 * y1 + y2) / (dt_s * dt_s)
        self.envelope = max(demand, self.envelope * self.governor_decay)
        allowed = self.governor_margin * acceleration_limit
        target = 1.0 if self.envelope <= allowed else allowed / self.envelope
        self.gain += (target - self.gain) * (self.governor_attack if target < self.gain
                                             else 1.0 - self.governor_decay)

    def reset(self) -> None:
        self.compensator.reset()
        for block in (self.prefilter_feedback, self.prefilter_feedthrough, self.derivative,
                      self.olc, self.preview):
            if block is not None:
                block.reset()
        self.prefilter_delay.reset()
        self.error = 0.0
        self.feed_forward = 0.0
        self.gain = 1.0
        self.envelope = 0.0
        self.output_history = [0.0, 0.0]
        self.shadow.reset()


FEEDBACK_INPUTS = (
    'subject_specific_force_z', 'subject_angular_rate_roll', 'subject_angular_rate_pitch',
    'base_specific_force_z', 'base_angular_rate_roll', 'base_angular_rate_pitch',
    'pose_heave', 'pose_roll', 'pose_pitch', 'velocity_heave', 'velocity_roll', 'velocity_pitch')
"""Inputs of :meth:`HexapodController.feedback_model`: deviations from rest (specific forces
minus gravity, m/s²; rates rad/s; the hexapod pose m, rad and velocity m/s, rad/s)."""


class FeedbackModel(NamedTuple):
    """The controller's feedback path as one discrete LTI system at its rate.

    ``x[k+1] = a x + b m``, ``setpoint = c x + d m`` with ``m`` ordered as
    :data:`FEEDBACK_INPUTS` and the set-point (heave m, roll rad, pitch rad) as outputs.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    validity: str
    """when the model equals :meth:`HexapodController.step` (round-off aside)"""


def _vector(values: Sequence[float] | None, size: int, name: str) -> tuple[float, ...]:
    if values is None or len(values) != size:
        msg = f'{name} must have {size} values, got {values!r}'
        raise HexapodControllerError(msg)
    return tuple(float(v) for v in values)


class HexapodController:
    """The per-DoF hexapod controller; see the module docstring.

    Parameters
    ----------
    config
        The ``hexapod_controller`` section.
    limits
        Hexapod limits (from the plant configuration).
    parameters
        Continuous designs per DoF; read from ``config.parameter_file`` if omitted.
    """

    def __init__(self, config: HexapodControllerConfig, limits: HexapodLimits,
                 parameters: Mapping[str, DofParameters] | None = None):
        self.config = config
        self.limits = limits
        if parameters is None:
            path = config.parameter_file or default_parameter_file()
            parameters = load_controller_parameters(path)
        missing = [dof for dof in DOFS if dof not in parameters]
        if missing:
            msg = f'parameters for {missing[0]!r} are missing'
            raise HexapodControllerError(msg)
        self.dt_nominal_s = 1.0 / config.rate_hz
        self._channels = {
            dof: _DofChannel(dof, config.mode(dof), parameters[dof], config, limits.stroke[i])
            for i, dof in enumerate(DOFS)}
        self._limiters = {dof: _Limiter(limits.stroke[i], limits.velocity[i],
                                        limits.acceleration[i]) for i, dof in enumerate(DOFS)}
        self.supervisor = SafetySupervisor(config.stale_timeout_s, config.recovery_time_s)
        self._rng = np.random.default_rng(config.preview_seed)
        self.preview_lookahead_s = max(parameters[d].preview_lookahead_s for d in DOFS)
        self._hold_targets: dict[str, float] | None = None
        self._tilt_sample: tuple[float, ...] | None = None
        self._tilt_age_s = 0.0

    def reset(self) -> None:
        for channel in self._channels.values():
            channel.reset()
        for limiter in self._limiters.values():
            limiter.reset()
        self.supervisor.reset()
        self._hold_targets = None
        self._tilt_sample = None
        self._tilt_age_s = 0.0
        self._rng = np.random.default_rng(self.config.preview_seed)

    # --- input handling ----------------------------------------------------------------------
    def _finite(self, inputs: ControllerInputs) -> bool:
        try:
            arrays = [inputs.subject_specific_force, inputs.subject_angular_rate,
                      inputs.base_specific_force, inputs.base_angular_rate, inputs.tilt,
                      inputs.hexapod_pose, inputs.hexapod_velocity]
            sizes = [3, 3, 3, 3, 4, 6, 6]
            for values, size in zip(arrays, sizes, strict=True):
                if len(values) != size or not all(math.isfinite(v) for v in values):
                    return False
            if any(self.config.mode(d) == 'preview' for d in DOFS):
                heights = inputs.preview_heights
                if heights is None or len(heights) != 3 or \
                        not all(math.isfinite(v) for v in heights):
                    return False
            return math.isfinite(inputs.stamp_s)
        except TypeError:
            return False

    # --- stepping ----------------------------------------------------------------------------
    def step(self, measurement: ControllerInputs, dt_s: float) -> HexapodCommand:
        """Advance one sample of ``dt_s`` (normally ``1/rate_hz``) and return the set-point."""
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            msg = f'dt_s must be finite and > 0 s, got {dt_s!r} s'
            raise HexapodControllerError(msg)
        good = bool(measurement.valid) and self._finite(measurement)
        was_safe = self.supervisor.safe
        state = self.supervisor.update(measurement.stamp_s if good else -math.inf, good, dt_s)
        if was_safe and state == 'ok':
            for channel in self._channels.values():
                channel.reset()
        if state in ('stale', 'recovering'):
            self._hold_targets = None
            return self._ramp_to_neutral(dt_s, state)
        if not good:
            return self._hold(dt_s, state)
        self._hold_targets = None
        targets = self._targets(measurement)
        return self._apply(targets, dt_s, state)

    def _targets(self, m: ControllerInputs) -> dict[str, float]:
        g = self.config.gravity_mps2
        pose, velocity = m.hexapod_pose, m.hexapod_velocity
        tilt = tuple(float(v) for v in m.tilt)
        roll_tc, pitch_tc, roll_rate_tc, pitch_rate_tc = tilt
        command = {'heave': (0.0, 0.0), 'roll': (roll_tc, roll_rate_tc),
                   'pitch': (pitch_tc, pitch_rate_tc)}
        # The tilt command is a 10 ms staircase; the CLC pre-filter is biproper (≈ 8·10⁴ s⁻²
        # at high frequency), so each stair would enter the loop as an acceleration spike.
        # Between samples the CLC channels extrapolate it with its own rate (first-order hold).
        if tilt != self._tilt_sample:
            self._tilt_sample, self._tilt_age_s = tilt, 0.0
        else:
            self._tilt_age_s = min(self._tilt_age_s + self.dt_nominal_s,
                                   self.config.tilt_extrapolation_max_s)
        age = self._tilt_age_s
        extrapolated = {'heave': (0.0, 0.0),
                        'roll': (roll_tc + roll_rate_tc * age, roll_rate_tc),
                        'pitch': (pitch_tc + pitch_rate_tc * age, pitch_rate_tc)}
        # Subject heave acceleration: ``imu/subject`` is in leveled axes (interface contract),
        # where gravity stays g along z whatever the HTP's tilt, so the heave is f_z − g.
        # (Subtracting the gravity along the *tilted* HTP axis, g·cosφ·cosϑ, from a leveled f_z
        # left a spurious +g(1 − cosφ cosϑ): 0.108 m/s² at 8.5° of tilt coordination, which the
        # washout and integrator turned into a heave pinned at the stroke limit.)
        targets = {}
        noisy_heights: tuple[float, ...] | None = None
        for dof, channel in self._channels.items():
            index = _POSE_INDEX[dof]
            q_cmd, qd_cmd = command[dof]
            if dof == 'heave':
                measured = float(m.subject_specific_force[2]) - g
                base_signal = float(m.base_specific_force[2]) - g
            else:
                axis = 0 if dof == 'roll' else 1
                measured = channel.derivative.step(float(m.subject_angular_rate[axis]))
                base_signal = float(m.base_angular_rate[axis])
            mode = channel.mode
            if mode == 'off':
                targets[dof] = q_cmd
                continue
            if mode == 'olc':
                targets[dof] = q_cmd - channel.olc.step(base_signal)
                continue
            q_cmd, qd_cmd = extrapolated[dof]
            feedthrough = 0.0
            if channel.prefilter_feedthrough is not None:
                feedthrough = channel.prefilter_delay.step(
                    channel.prefilter_feedthrough.step(q_cmd))
            a_set = channel.prefilter_feedback.step(q_cmd) + feedthrough
            w = channel.omega_wo
            a_washout = -(w * w * (float(pose[index]) - q_cmd)
                          + 2.0 * w * (float(velocity[index]) - qd_cmd))
            # The governor scales the feedback only: the tilt command keeps its response.
            feedback = a_washout - measured
            channel.error = a_set + channel.gain * feedback
            output = channel.compensator.output(channel.error)
            channel.govern(feedback, self.dt_nominal_s, self._limiters[dof].a_max)
            channel.feed_forward = 0.0
            if mode == 'preview':
                if noisy_heights is None:
                    noisy_heights = self._measured_heights(m.preview_heights)
                road = sum(w * h for w, h in zip(channel.preview_weights, noisy_heights,
                                                 strict=True))
                channel.feed_forward = -channel.preview.step(road)
            targets[dof] = output + channel.feed_forward
        return targets

    def _measured_heights(self, heights: Sequence[float]) -> tuple[float, ...]:
        """Previewed heights with the sensor model: one white-noise draw per wheel and step."""
        sigma = self.config.preview_noise_std_m
        if sigma <= 0.0:
            return tuple(float(h) for h in heights)
        noise = self._rng.standard_normal(3) * sigma
        return tuple(float(h) + float(n) for h, n in zip(heights, noise, strict=True))

    def _apply(self, targets: dict[str, float], dt_s: float, state: str) -> HexapodCommand:
        pose = [0.0] * 6
        acceleration = [0.0] * 6
        modes = []
        for dof, channel in self._channels.items():
            limiter = self._limiters[dof]
            target = targets[dof]
            if not math.isfinite(target):
                # Defensive: a diverged filter never reaches the hexapod.
                channel.reset()
                target = limiter.q
            governed = channel.mode in ('clc', 'preview')
            conditioned = (governed and self.config.anti_windup
                           and channel.compensator.feedthrough != 0.0)
            if conditioned:
                # Conditioned anti-windup (Hanus 1987): where the target is out of the
                # limiter's one-step reach, the compensator input is changed so that its output
                # *is* the reachable target; the compensator state stays that of the applied
                # set-point. (An observer fed the limiter output closes an unstable inner loop
                # through the limiter's lag of up to 180° at 10 Hz, docs/control.md §2.1.)
                low, high = limiter.feasible(dt_s)
                if not low <= target <= high:
                    feasible = min(max(target, low), high)
                    channel.error += (feasible - target) / channel.compensator.feedthrough
                    target = feasible
            applied = limiter.step(target, dt_s)
            if conditioned:
                channel.compensator.update(channel.error)
            elif governed:
                # Strictly proper discrete compensator ('zoh'): observer-based anti-windup.
                channel.compensator.update(
                    channel.error,
                    applied - channel.feed_forward if self.config.anti_windup else None)
            index = _POSE_INDEX[dof]
            pose[index] = applied
            acceleration[index] = limiter.a
            modes.append(MODES[channel.mode])
        return HexapodCommand(tuple(pose), tuple(acceleration), tuple(modes), state)

    def _hold(self, dt_s: float, state: str) -> HexapodCommand:
        if self._hold_targets is None:
            self._hold_targets = {dof: lim.stopping_point() for dof, lim in self._limiters.items()}
        pose = [0.0] * 6
        acceleration = [0.0] * 6
        for dof, limiter in self._limiters.items():
            index = _POSE_INDEX[dof]
            pose[index] = limiter.step(self._hold_targets[dof], dt_s)
            acceleration[index] = limiter.a
        modes = tuple(MODES[self._channels[d].mode] for d in DOFS)
        return HexapodCommand(tuple(pose), tuple(acceleration), modes, state)

    def _ramp_to_neutral(self, dt_s: float, state: str) -> HexapodCommand:
        pose = [0.0] * 6
        acceleration = [0.0] * 6
        for dof, limiter in self._limiters.items():
            index = _POSE_INDEX[dof]
            pose[index] = limiter.step(0.0, dt_s)
            acceleration[index] = limiter.a
        return HexapodCommand(tuple(pose), tuple(acceleration), (MODE_SAFE,) * 3, state)

    def feedback_model(self) -> FeedbackModel:
        """The feedback path of every DoF as one LTI system (the road-response analysis).

        With the tilt command zero the pre-filters and the washout reference stay at rest; while
        no limiter acts the set-point is the compensator (CLC) or washed-out integrator (OLC)
        output, and while the governor's envelope stays below its margin the loop gain is 1.
        The heave measurement is the leveled specific force minus g, linear in the inputs
        whatever the tilt. Built from the very blocks
        :meth:`step` runs, so both agree to round-off inside that regime (test).
        """
        blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        n_in = len(FEEDBACK_INPUTS)
        index = {name: i for i, name in enumerate(FEEDBACK_INPUTS)}
        # each block: (A, B (n × n_in), C (3 × n), D (3 × n_in)) in the stacked state
        for row, (dof, channel) in enumerate(self._channels.items()):
            mode = channel.mode
            if mode == 'preview':
                msg = 'feedback_model: preview mode has a road feed-forward, not modelled here'
                raise HexapodControllerError(msg)
            if mode == 'off':
                continue
            if mode == 'olc':
                signal = ('base_specific_force_z' if dof == 'heave'
                          else f'base_angular_rate_{dof}')
                a, b, c, d = channel.olc.state_space()
                select = np.zeros((1, n_in))
                select[0, index[signal]] = 1.0
                out = np.zeros((3, 1))
                out[row, 0] = -1.0
                blocks.append((a, b @ select, out @ c, out @ (d @ select)))
                continue
            w = channel.omega_wo
            washout = np.zeros((1, n_in))
            washout[0, index[f'pose_{dof}']] = -w * w
            washout[0, index[f'velocity_{dof}']] = -2.0 * w
            a_k, b_k, c_k, d_k = channel.compensator.state_space()
            out = np.zeros((3, 1))
            out[row, 0] = 1.0
            if dof == 'heave':
                measured = np.zeros((1, n_in))
                measured[0, index['subject_specific_force_z']] = 1.0
                error_d = washout - measured              # error = error_d · m
                blocks.append((a_k, b_k @ error_d, out @ c_k, out @ (d_k @ error_d)))
                continue
            # roll/pitch: measured = derivative(subject rate): states [derivative; compensator]
            a_d, b_d, c_d, d_d = channel.derivative.state_space()
            rate = np.zeros((1, n_in))
            rate[0, index[f'subject_angular_rate_{dof}']] = 1.0
            n_d, n_k = a_d.shape[0], a_k.shape[0]
            # error = washout·m − (c_d x_d + d_d rate·m)
            error_x = np.hstack([-c_d, np.zeros((1, n_k))])
            error_m = washout - d_d @ rate
            a = np.block([[a_d, np.zeros((n_d, n_k))], [np.zeros((n_k, n_d)), a_k]])
            a[n_d:] += b_k @ error_x
            b = np.vstack([b_d @ rate, b_k @ error_m])
            c = out @ (np.hstack([np.zeros((1, n_d)), c_k]) + d_k @ error_x)
            blocks.append((a, b, c, out @ (d_k @ error_m)))
        n = sum(block[0].shape[0] for block in blocks)
        a = np.zeros((n, n))
        b = np.zeros((n, n_in))
        c = np.zeros((3, n))
        d = np.zeros((3, n_in))
        start = 0
        for a_i, b_i, c_i, d_i in blocks:
            rows = slice(start, start + a_i.shape[0])
            a[rows, rows] = a_i
            b[rows] = b_i
            c[:, rows] = c_i
            d += d_i
            start += a_i.shape[0]
        return FeedbackModel(a, b, c, d, validity=(
            'tilt command zero, no limiter acting, governor envelope below its margin, '
            'hexapod angles small'))

    def diagnostics(self) -> dict[str, Any]:
        """Supervisor state and the limiter states (for a diagnostics topic)."""
        info = self.supervisor.diagnostics()
        info['limiters'] = {dof: {'position': lim.q, 'velocity': lim.v}
                            for dof, lim in self._limiters.items()}
        return info
