"""Scenario files of the headless runner: loading and validation.

A scenario is a YAML mapping; only ``model`` is required. The schema (units, frames, signs)::

    model: full                  # full | simplified | planar
    duration: 20.0               # s, simulated time
    dt: 0.001                    # s, integration step; default: the model's default_dt
    vehicle: default             # or a path to a vehicle YAML (relative to the scenario file)
    initial:
      position: [0, 0, -1.0]     # world ENU, m; z = 0 at the surface, negative below
      rpy: [0, 0, 0]             # roll, pitch, yaw (ZYX Euler, body to world), rad
      velocity: [0, 0, 0]        # body frame (x fwd, y left, z up), m/s
      angular_velocity: [0, 0, 0]  # body frame, rad/s
      joints: [0, 0, 0, 0]       # rad, paper order; default: the command at t = 0
    joints:                      # open-loop commanded angles, rad:
      peduncle: {bias: 0.0, terms: [[0.4, 8.0, 0.0]]}   # bias + sum a sin(w t + phi)
      caudal: {terms: [[0.4, 8.0, 1.5707963268]]}       # [a rad, w rad/s, phi rad]
      pectoral_right: {bias: 0.0}
      pectoral_left: {bias: 0.0}
    thrust: {magnitude: 1.0, direction: [1, 0, 0]}     # simplified model only; N, body frame
    forces: {lift: true, drag: true, buoyancy: true, gravity: true, added_mass: paper}

Closed loop (paper section 6.2): the gait drives the tail joints and the depth controller
the pectoral fins, so ``joints`` may only give inputs to the joints neither drives::

    gait: {name: forward, amplitudes: [0.4189, 0.6283], frequency: 14.0}  # rad, rad/s
    controllers:
      depth: {setpoint: 0.38, kp: 78.7, ki: 7.87, kd: 7.87, fin_limit: 40.0,
              integral_limit: 0.15, output_sign: -1}  # m below the surface; deg per m ...
      heading: {setpoint: [[0.0, 0.0], [30.0, 1.0]], interpolation: hold, kp: 0.32,
                ki: 0.0, kd: 0.08, output_limit: 30.0, output_sign: -1}   # [t s, yaw rad]
    sensors: {compass_rate: 8.0, pressure_rate: 20.0, command_rate: 50.0,   # Hz
              model: emulated, compass_noise: 1.0, pressure_noise: 0.3, seed: 0}

Every problem in a file is collected and reported at once, each naming its key in dotted form
with list indices, e.g. ``initial.position[2]``; see :class:`ScenarioError`. Unknown keys are
errors (with a "did you mean" hint), as are duplicate keys, booleans where numbers are expected,
non-finite numbers and values out of the documented ranges.

Design notes
------------
- The heading schedule ``[[t, yaw], ...]`` is piecewise constant (zero-order hold: the target
  steps to ``yaw`` at time ``t``, as in the paper's figure 12 where an operator changes the
  target), unless ``interpolation: linear`` is given.
- Controller gains use the units of the ROS controller nodes' parameters (the paper's degree
  units), so the same scenario drives the in-process loop and the ROS graph unchanged.
- Sensor and command rates are scenario keys (defaults :data:`COMPASS_RATE`,
  :data:`PRESSURE_RATE`, :data:`COMMAND_RATE`) because they shape the closed-loop response.
- ``output_sign`` of each controller is a key (default: the control core's) because the fin
  sign convention was not settled between fish_control and fish_sim when this was written;
  the shipped ``depth_hold.yaml`` sets -1, the paper's printed law, which converges on
  fish_sim (positive fin angle = leading edge down).
- Joint commands are checked against pi/2 here and against the vehicle's servo travel when
  the model is built (:func:`fish_bringup.headless.check_travel`).
"""

from __future__ import annotations

import difflib
import inspect
import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np
import yaml

#: Joint names in the paper's order (u1 ... u4).
JOINT_NAMES = ("peduncle", "caudal", "pectoral_right", "pectoral_left")
#: The two tail joints (u1, u2) and the two pectoral fins (u3, u4).
TAIL_JOINTS = JOINT_NAMES[:2]
FIN_JOINTS = JOINT_NAMES[2:]
#: Dynamics models of the fish_sim core.
MODELS = ("full", "simplified", "planar")
#: Added-mass options of the fish_sim core (``none``: vacuum, for geometric-phase checks).
ADDED_MASS = ("paper", "lamb", "none")
#: Tail gaits of the closed loop (fish_control gait factories with parameters a1, a2, w),
#: used when the control core cannot be imported.
GAIT_NAMES = ("forward", "forward_experiment", "rudder_turn", "tail_yaw",
              "tail_yaw_experiment")
#: Sensor models of the closed loop: ``emulated`` renders the truth into the devices' bytes
#: with the fish_drivers emulators and parses them with the drivers' own parsers (the path
#: the ROS sim transport runs); ``ideal`` samples the truth at the device rates, exactly.
SENSOR_MODELS = ("emulated", "ideal")

#: HMR3300 heading-mode output rate, Hz (datasheet default).
COMPASS_RATE = 8.0
#: Rate at which the PDCR4010 ADC bridge reports pressure, Hz (fish_drivers pdcr4010.RATE_HZ).
PRESSURE_RATE = 20.0
#: Rate at which the gait generator publishes servo commands, Hz (its ``rate`` parameter).
COMMAND_RATE = 50.0
#: HMR3300 heading noise, deg RMS (datasheet accuracy; the fish_drivers emulator default).
COMPASS_NOISE = 1.0
#: PDCR4010 chain noise, ADC counts RMS (fish_drivers calibration default, an assumption).
PRESSURE_NOISE = 0.3

#: Largest accepted duration, s.
MAX_DURATION = 3600.0
#: Largest accepted integration step, s.
MAX_DT = 0.05
#: Largest accepted peak joint command |bias| + sum |amplitude|, rad.
MAX_JOINT_ANGLE = math.pi / 2
#: Largest accepted joint input frequency, rad/s.
MAX_FREQUENCY = 200.0
#: Largest accepted number of sine terms per joint.
MAX_TERMS = 16
#: Largest accepted thrust magnitude, N.
MAX_THRUST = 50.0
#: Largest accepted initial body speed per axis, m/s, and angular rate per axis, rad/s.
MAX_SPEED = 5.0
MAX_RATE = 20.0
#: Deepest accepted initial position and depth setpoint, m.
MAX_DEPTH = 100.0
#: Largest accepted horizontal initial coordinate, m.
MAX_XY = 1.0e4


class ScenarioError(ValueError):
    """A scenario failed to load or validate.

    Parameters
    ----------
    problems : list of (str, str)
        ``(key, reason)`` pairs; ``key`` is the dotted path of the offending entry
        (``initial.position[2]``), or ``""`` for the document itself.
    source : str, optional
        File name (or ``"<string>"``) shown before each problem.

    Attributes
    ----------
    problems, source
        As given.
    keys : list of str
        The offending keys, in the order found.
    """

    def __init__(self, problems, source="<scenario>"):
        self.problems = list(problems)
        self.source = source
        self.keys = [key for key, _ in self.problems]
        super().__init__(self.format())

    def format(self):
        """Return one line per problem: ``source: key: reason``."""
        return "\n".join(
            f"{self.source}: {key}: {reason}" if key else f"{self.source}: {reason}"
            for key, reason in self.problems
        )


# --------------------------------------------------------------------------------------------
# Data model
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class JointInput:
    """Commanded angle of one joint: ``bias + sum_k a_k sin(w_k t + phi_k)``.

    Parameters
    ----------
    bias : float
        Constant term u_i0, rad.
    terms : tuple of (float, float, float)
        ``(amplitude rad, frequency rad/s, phase rad)`` of each sine term.
    """

    bias: float = 0.0
    terms: tuple = ()

    def value(self, t):
        """Return the commanded angle, rad, at time ``t`` (s; scalar or array)."""
        t = np.asarray(t, dtype=float)
        out = np.full(t.shape, self.bias)
        for amplitude, frequency, phase in self.terms:
            out = out + amplitude * np.sin(frequency * t + phase)
        return out if out.ndim else float(out)

    def rate(self, t):
        """Return the commanded angular rate, rad/s, at time ``t`` (s)."""
        t = np.asarray(t, dtype=float)
        out = np.zeros(t.shape)
        for amplitude, frequency, phase in self.terms:
            out = out + amplitude * frequency * np.cos(frequency * t + phase)
        return out if out.ndim else float(out)

    @property
    def peak(self):
        """Upper bound of the absolute commanded angle, rad."""
        return abs(self.bias) + sum(abs(a) for a, _, _ in self.terms)

    @property
    def oscillates(self):
        """True if any term has a non-zero amplitude and frequency."""
        return any(a != 0.0 and w != 0.0 for a, w, _ in self.terms)


@dataclass(frozen=True)
class Initial:
    """Initial state. Position world ENU (m), rpy ZYX (rad), velocities body frame."""

    position: tuple = (0.0, 0.0, -1.0)
    rpy: tuple = (0.0, 0.0, 0.0)
    velocity: tuple = (0.0, 0.0, 0.0)
    angular_velocity: tuple = (0.0, 0.0, 0.0)
    joints: tuple | None = None


@dataclass(frozen=True)
class Thrust:
    """Constant tail thrust of the simplified model: magnitude N, unit direction body frame."""

    magnitude: float = 0.0
    direction: tuple = (1.0, 0.0, 0.0)


@dataclass(frozen=True)
class Forces:
    """Switches of the external forces (fish_sim ``ForceSwitches``)."""

    lift: bool = True
    drag: bool = True
    buoyancy: bool = True
    gravity: bool = True
    added_mass: str = "paper"


@dataclass(frozen=True)
class Gait:
    """Tail gait of the closed loop (a fish_control named gait).

    ``amplitudes`` (a1, a2) rad and ``frequency`` w rad/s; None keeps the gait factory's
    default (the paper's simulation values).
    """

    name: str = "forward"
    amplitudes: tuple | None = None
    frequency: float | None = None


@dataclass(frozen=True)
class DepthLoop:
    """Cycle-averaged depth controller (paper section 6.2), node parameter units.

    ``setpoint`` m below the surface (positive down); ``kp`` deg fin per m error, ``ki`` deg
    per (m s), ``kd`` deg per (m/s); ``fin_limit`` deg; ``integral_limit`` m s.
    ``output_sign`` +1 or -1 multiplies the law; -1 is the paper's printed
    ``u = -kp e ...``, right for fish_sim's fins (positive angle = leading edge down). When
    the file gives none, :func:`parse_scenario` fills in the fish_control
    ``DepthController`` default (-1 without the control core).
    """

    setpoint: float = 0.38
    kp: float = 78.7
    ki: float = 7.87
    kd: float = 7.87
    fin_limit: float = 40.0
    integral_limit: float = 0.15
    output_sign: float | None = None


@dataclass(frozen=True)
class HeadingLoop:
    """Cycle-averaged heading controller (paper section 6.2), node parameter units.

    ``setpoint`` is a tuple of ``(t s, yaw rad)`` points (ENU yaw, counter-clockwise from
    east, positive left turn), held (``interpolation="hold"``) or interpolated
    (``"linear"``). Gains: ``kp`` deg bias per deg error, ``ki`` per s, ``kd`` s;
    ``output_limit`` largest tail bias, deg (the paper gives none; fish_control's 30 deg).
    ``output_sign`` -1 (the paper's printed ``gamma = -kp e``: a positive bias swings the
    tail to starboard and turns clockwise) or +1. When the file gives none,
    :func:`parse_scenario` fills in the fish_control ``HeadingController`` default (-1
    without the control core).
    """

    setpoint: tuple = ((0.0, 0.0),)
    interpolation: str = "hold"
    kp: float = 0.32
    ki: float = 0.0
    kd: float = 0.08
    output_limit: float = 30.0
    output_sign: float | None = None

    def target(self, t):
        """Return the heading target, rad (ENU yaw), at time ``t`` s (scalar or array)."""
        times = np.array([p[0] for p in self.setpoint])
        values = np.array([p[1] for p in self.setpoint])
        t = np.asarray(t, dtype=float)
        if self.interpolation == "linear":
            out = np.interp(t, times, values)
        else:
            index = np.searchsorted(times, t, side="right") - 1
            out = values[np.clip(index, 0, len(values) - 1)]
        return out if np.ndim(out) else float(out)

    @property
    def last_change(self):
        """Time, s, after which the target no longer changes."""
        return float(self.setpoint[-1][0]) if len(self.setpoint) > 1 else 0.0


@dataclass(frozen=True)
class Sensors:
    """Sensors and command timing of the in-process closed loop.

    Attributes
    ----------
    compass_rate, pressure_rate, command_rate : float
        HMR3300 output rate, ADC bridge rate and servo command rate, Hz.
    model : str
        ``emulated`` (device bytes through the driver parsers) or ``ideal``.
    compass_noise : float
        Heading noise, deg RMS (``emulated`` only; tilt noise scales with it, 0.4 / 1.0).
    pressure_noise : float
        Pressure noise, ADC counts RMS (``emulated`` only).
    seed : int
        Seed of the noise generators.
    """

    compass_rate: float = COMPASS_RATE
    pressure_rate: float = PRESSURE_RATE
    command_rate: float = COMMAND_RATE
    model: str = "emulated"
    compass_noise: float = COMPASS_NOISE
    pressure_noise: float = PRESSURE_NOISE
    seed: int = 0


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build with :func:`load_scenario` or :func:`parse_scenario`.

    Attributes
    ----------
    model : str
        ``full``, ``simplified`` or ``planar``.
    duration : float
        Simulated time, s.
    dt : float or None
        Integration step, s; None for the model's default.
    vehicle : str
        ``"default"`` or an absolute path of a vehicle YAML.
    initial : Initial
    joints : dict of str to JointInput
        Every joint of :data:`JOINT_NAMES` (zero input where the file gives none).
    thrust : Thrust or None
    forces : Forces
    gait : Gait or None
    depth : DepthLoop or None
    heading : HeadingLoop or None
    sensors : Sensors
    source : str
        Where the scenario came from (file path or ``"<string>"``).
    """

    model: str
    duration: float = 20.0
    dt: float | None = None
    vehicle: str = "default"
    initial: Initial = field(default_factory=Initial)
    joints: dict = field(default_factory=lambda: {n: JointInput() for n in JOINT_NAMES})
    thrust: Thrust | None = None
    forces: Forces = field(default_factory=Forces)
    gait: Gait | None = None
    depth: DepthLoop | None = None
    heading: HeadingLoop | None = None
    sensors: Sensors = field(default_factory=Sensors)
    source: str = "<string>"

    @property
    def closed_loop(self):
        """True if a controller is configured."""
        return self.depth is not None or self.heading is not None

    def joint_command(self, t):
        """Return the open-loop joint command, rad, shape (4,), at time ``t`` s."""
        return np.array([self.joints[name].value(t) for name in JOINT_NAMES], dtype=float)

    def with_duration(self, duration):
        """Return a copy with another duration, s (validated)."""
        v = _Validator(self.source)
        duration = v.number(duration, "duration", low=0.0, high=MAX_DURATION, low_open=True)
        v.raise_if_any()
        return replace(self, duration=duration)

    def to_dict(self):
        """Return the scenario as plain YAML/JSON types, every default filled in.

        The result validates again with :func:`parse_scenario` to an equal scenario (keys
        whose value is None, and ``source``, are left out).
        """

        def plain(obj):
            if hasattr(obj, "__dataclass_fields__"):
                return {f.name: plain(getattr(obj, f.name)) for f in fields(obj)}
            if isinstance(obj, dict):
                return {k: plain(v) for k, v in obj.items()}
            if isinstance(obj, (tuple, list)):
                return [plain(v) for v in obj]
            return obj

        out = plain(self)
        out["joints"] = {n: {"bias": j.bias, "terms": [list(t) for t in j.terms]}
                         for n, j in self.joints.items()}
        if self.heading is not None:
            out["heading"]["setpoint"] = [list(p) for p in self.heading.setpoint]
        controllers = {k: out.pop(k) for k in ("depth", "heading")}
        out["controllers"] = {k: v for k, v in controllers.items() if v is not None} or None
        out.pop("source")

        def prune(obj):
            if isinstance(obj, dict):
                return {k: prune(v) for k, v in obj.items() if v is not None}
            return obj

        return prune(out)


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def _key(path, child):
    """Join a dotted key path and a child key or list index."""
    if isinstance(child, int):
        return f"{path}[{child}]"
    return f"{path}.{child}" if path else str(child)


def _type_name(value):
    if value is None:
        return "null"
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "a list", dict: "a mapping"}.get(type(value), type(value).__name__)


class _Validator:
    """Collects ``(key, reason)`` problems; each check returns None on failure."""

    def __init__(self, source):
        self.source = source
        self.problems = []

    def fail(self, key, reason):
        self.problems.append((key, reason))

    def raise_if_any(self):
        if self.problems:
            raise ScenarioError(self.problems, self.source)

    def mapping(self, value, key, allowed, required=()):
        """Check a mapping with only ``allowed`` keys (and every ``required`` one)."""
        if not isinstance(value, dict):
            self.fail(key, f"must be a mapping, got {_type_name(value)}")
            return None
        ok = True
        for name in value:
            if not isinstance(name, str):
                self.fail(key, f"keys must be strings, got {name!r}")
                ok = False
            elif name not in allowed:
                hint = difflib.get_close_matches(name, allowed, n=1)
                extra = f"; did you mean '{hint[0]}'?" if hint else ""
                self.fail(_key(key, name), "unknown key (expected one of: "
                          f"{', '.join(allowed)}){extra}")
                ok = False
        for name in required:
            if name not in value:
                self.fail(_key(key, name), "required key is missing")
                ok = False
        return value if ok else {k: v for k, v in value.items() if k in allowed}

    def number(self, value, key, low=None, high=None, low_open=False, high_open=False):
        """Check a finite real number within the (inclusive unless *_open) bounds."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f"must be a number, got {_type_name(value)} {value!r}")
            return None
        value = float(value)
        if not math.isfinite(value):
            self.fail(key, f"must be finite, got {value!r}")
            return None
        if low is not None and (value < low or (low_open and value == low)):
            self.fail(key, f"must be {'>' if low_open else '>='} {low:g}, got {value:g}")
            return None
        if high is not None and (value > high or (high_open and value == high)):
            self.fail(key, f"must be {'<' if high_open else '<='} {high:g}, got {value:g}")
            return None
        return value

    def boolean(self, value, key):
        if not isinstance(value, bool):
            self.fail(key, f"must be true or false, got {_type_name(value)} {value!r}")
            return None
        return value

    def choice(self, value, key, options):
        if not isinstance(value, str):
            self.fail(key, f"must be a string (one of: {', '.join(options)}), "
                      f"got {_type_name(value)} {value!r}")
            return None
        if value not in options:
            self.fail(key, f"must be one of: {', '.join(options)}; got {value!r}")
            return None
        return value

    def sequence(self, value, key, length=None, min_length=0, max_length=None):
        if not isinstance(value, list):
            self.fail(key, f"must be a list, got {_type_name(value)} {value!r}")
            return None
        if length is not None and len(value) != length:
            self.fail(key, f"must have {length} elements, got {len(value)}")
            return None
        if len(value) < min_length:
            self.fail(key, f"must have at least {min_length} element(s), got {len(value)}")
            return None
        if max_length is not None and len(value) > max_length:
            self.fail(key, f"must have at most {max_length} elements, got {len(value)}")
            return None
        return value

    def vector(self, value, key, length, bounds):
        """Check a list of ``length`` numbers; ``bounds`` is (low, high) or one per element."""
        items = self.sequence(value, key, length=length)
        if items is None:
            return None
        if not isinstance(bounds, list):
            bounds = [bounds] * length
        pairs = enumerate(zip(items, bounds, strict=True))
        out = [self.number(x, _key(key, i), *b) for i, (x, b) in pairs]
        return None if any(x is None for x in out) else tuple(out)


# --------------------------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------------------------

_TOP_KEYS = ("model", "duration", "dt", "vehicle", "initial", "joints", "thrust", "forces",
             "gait", "controllers", "sensors")


def _parse_initial(v, node):
    node = v.mapping(node, "initial",
                     ("position", "rpy", "velocity", "angular_velocity", "joints"))
    if node is None:
        return Initial()
    out = {}
    if "position" in node:
        count = len(v.problems)
        out["position"] = v.vector(node["position"], "initial.position", 3, [
            (-MAX_XY, MAX_XY), (-MAX_XY, MAX_XY), (-MAX_DEPTH, 0.0)])
        for i in range(count, len(v.problems)):
            key, reason = v.problems[i]
            if key == "initial.position[2]" and reason.startswith("must be <="):
                v.problems[i] = (key, reason + " (world ENU: z = 0 at the surface, "
                                 "negative below)")
    if "rpy" in node:
        out["rpy"] = v.vector(node["rpy"], "initial.rpy", 3, [
            (-math.pi, math.pi), (-math.pi / 2, math.pi / 2), (-2 * math.pi, 2 * math.pi)])
    if "velocity" in node:
        out["velocity"] = v.vector(node["velocity"], "initial.velocity", 3,
                                   (-MAX_SPEED, MAX_SPEED))
    if "angular_velocity" in node:
        out["angular_velocity"] = v.vector(node["angular_velocity"],
                                           "initial.angular_velocity", 3, (-MAX_RATE, MAX_RATE))
    if "joints" in node:
        out["joints"] = v.vector(node["joints"], "initial.joints", 4,
                                 (-MAX_JOINT_ANGLE, MAX_JOINT_ANGLE))
    return Initial(**{k: x for k, x in out.items() if x is not None})


def _parse_joint(v, node, key):
    node = v.mapping(node, key, ("bias", "terms"))
    if node is None:
        return None
    bias = 0.0
    if "bias" in node:
        bias = v.number(node["bias"], _key(key, "bias"), -MAX_JOINT_ANGLE, MAX_JOINT_ANGLE)
    terms = []
    if "terms" in node:
        items = v.sequence(node["terms"], _key(key, "terms"), max_length=MAX_TERMS)
        for i, term in enumerate(items or []):
            tkey = _key(_key(key, "terms"), i)
            if not isinstance(term, list) or len(term) != 3:
                v.fail(tkey, "must be [amplitude rad, frequency rad/s, phase rad], got "
                       f"{term!r}")
                continue
            parsed = (v.number(term[0], _key(tkey, 0), -MAX_JOINT_ANGLE, MAX_JOINT_ANGLE),
                      v.number(term[1], _key(tkey, 1), 0.0, MAX_FREQUENCY),
                      v.number(term[2], _key(tkey, 2), -100.0, 100.0))
            if None not in parsed:
                terms.append(parsed)
    if bias is None:
        return None
    joint = JointInput(bias=bias, terms=tuple(terms))
    if joint.peak > MAX_JOINT_ANGLE + 1e-12:
        v.fail(key, f"peak command |bias| + sum |amplitude| = {joint.peak:.4g} rad exceeds "
               f"{MAX_JOINT_ANGLE:.4g} rad")
    return joint


def _parse_joints(v, node):
    node = v.mapping(node, "joints", JOINT_NAMES)
    joints = {name: JointInput() for name in JOINT_NAMES}
    for name in JOINT_NAMES:
        if node is not None and name in node:
            joint = _parse_joint(v, node[name], _key("joints", name))
            if joint is not None:
                joints[name] = joint
    return joints


def _parse_thrust(v, node):
    node = v.mapping(node, "thrust", ("magnitude", "direction"))
    if node is None:
        return None
    magnitude = 0.0
    if "magnitude" in node:
        magnitude = v.number(node["magnitude"], "thrust.magnitude", 0.0, MAX_THRUST)
    direction = (1.0, 0.0, 0.0)
    if "direction" in node:
        direction = v.vector(node["direction"], "thrust.direction", 3, (-1e3, 1e3))
        if direction is not None:
            norm = math.sqrt(sum(x * x for x in direction))
            if norm < 1e-9:
                v.fail("thrust.direction", "must be a non-zero vector")
                direction = None
            else:
                direction = tuple(x / norm for x in direction)
    if magnitude is None or direction is None:
        return None
    return Thrust(magnitude=magnitude, direction=direction)


def _parse_forces(v, node):
    names = ("lift", "drag", "buoyancy", "gravity", "added_mass")
    node = v.mapping(node, "forces", names)
    if node is None:
        return Forces()
    out = {}
    for name in names[:4]:
        if name in node:
            out[name] = v.boolean(node[name], _key("forces", name))
    if "added_mass" in node:
        out["added_mass"] = v.choice(node["added_mass"], "forces.added_mass", ADDED_MASS)
    return Forces(**{k: x for k, x in out.items() if x is not None})


def _parse_gait(v, node, gait_names):
    node = v.mapping(node, "gait", ("name", "amplitudes", "frequency"))
    if node is None:
        return None
    out = {}
    if "name" in node:
        out["name"] = v.choice(node["name"], "gait.name", gait_names)
    if "amplitudes" in node:
        out["amplitudes"] = v.vector(node["amplitudes"], "gait.amplitudes", 2,
                                     (-MAX_JOINT_ANGLE, MAX_JOINT_ANGLE))
    if "frequency" in node:
        out["frequency"] = v.number(node["frequency"], "gait.frequency", 0.0, MAX_FREQUENCY,
                                    low_open=True)
    if any(x is None for x in out.values()):
        return None
    return Gait(**out)


def _parse_gains(v, node, key, names):
    out = {}
    for name in names:
        if name in node:
            out[name] = v.number(node[name], _key(key, name), 0.0, 1.0e4)
    return out


def _parse_depth(v, node):
    key = "controllers.depth"
    node = v.mapping(node, key, ("setpoint", "kp", "ki", "kd", "fin_limit", "integral_limit",
                                 "output_sign"))
    if node is None:
        return None
    out = {}
    if "setpoint" in node:
        out["setpoint"] = v.number(node["setpoint"], _key(key, "setpoint"), 0.0, MAX_DEPTH)
    out.update(_parse_gains(v, node, key, ("kp", "ki", "kd", "integral_limit")))
    out.update(_parse_output(v, node, key, "fin_limit"))
    return None if any(x is None for x in out.values()) else DepthLoop(**out)


def _parse_output(v, node, key, limit_name):
    """Parse a loop's output limit (``limit_name``, deg) and ``output_sign`` if given."""
    out = {}
    if limit_name in node:
        out[limit_name] = v.number(node[limit_name], _key(key, limit_name), 0.0,
                                   math.degrees(MAX_JOINT_ANGLE), low_open=True)
    if "output_sign" in node:
        out["output_sign"] = _parse_sign(v, node["output_sign"], _key(key, "output_sign"))
    return out


def _parse_sign(v, value, key):
    if isinstance(value, bool) or value not in (1, -1):
        v.fail(key, f"must be 1 or -1, got {_type_name(value)} {value!r}")
        return None
    return float(value)


def _parse_schedule(v, value, key):
    if not isinstance(value, bool) and isinstance(value, (int, float)):
        yaw = v.number(value, key, -2 * math.pi, 2 * math.pi)
        return None if yaw is None else ((0.0, yaw),)
    items = v.sequence(value, key, min_length=1, max_length=10000)
    if items is None:
        return None
    points = []
    for i, point in enumerate(items):
        pkey = _key(key, i)
        if not isinstance(point, list) or len(point) != 2:
            v.fail(pkey, f"must be [t s, yaw rad], got {point!r}")
            return None
        t = v.number(point[0], _key(pkey, 0), 0.0, MAX_DURATION)
        yaw = v.number(point[1], _key(pkey, 1), -4 * math.pi, 4 * math.pi)
        if t is None or yaw is None:
            return None
        if points and t <= points[-1][0]:
            v.fail(_key(pkey, 0), f"times must increase, got {t:g} after {points[-1][0]:g}")
            return None
        points.append((t, yaw))
    if points[0][0] != 0.0:
        points.insert(0, (0.0, points[0][1]))
    return tuple(points)


def _parse_heading(v, node):
    key = "controllers.heading"
    node = v.mapping(node, key, ("setpoint", "interpolation", "kp", "ki", "kd",
                                 "output_limit", "output_sign"))
    if node is None:
        return None
    out = {}
    if "setpoint" in node:
        out["setpoint"] = _parse_schedule(v, node["setpoint"], _key(key, "setpoint"))
    if "interpolation" in node:
        out["interpolation"] = v.choice(node["interpolation"], _key(key, "interpolation"),
                                        ("hold", "linear"))
    out.update(_parse_gains(v, node, key, ("kp", "ki", "kd")))
    out.update(_parse_output(v, node, key, "output_limit"))
    return None if any(x is None for x in out.values()) else HeadingLoop(**out)


def _parse_sensors(v, node):
    rates = ("compass_rate", "pressure_rate", "command_rate")
    node = v.mapping(node, "sensors", rates + ("model", "compass_noise", "pressure_noise",
                                                "seed"))
    if node is None:
        return Sensors()
    out = {n: v.number(node[n], _key("sensors", n), 0.0, 1.0e4, low_open=True)
           for n in rates if n in node}
    if "model" in node:
        out["model"] = v.choice(node["model"], "sensors.model", SENSOR_MODELS)
    if "compass_noise" in node:
        out["compass_noise"] = v.number(node["compass_noise"], "sensors.compass_noise", 0.0,
                                        30.0)
    if "pressure_noise" in node:
        out["pressure_noise"] = v.number(node["pressure_noise"], "sensors.pressure_noise",
                                         0.0, 100.0)
    if "seed" in node:
        seed = node["seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            v.fail("sensors.seed", f"must be an integer >= 0, got {_type_name(seed)} {seed!r}")
        else:
            out["seed"] = seed
    return Sensors(**{k: x for k, x in out.items() if x is not None})


def _resolve_vehicle(v, value, base_dir):
    if not isinstance(value, str) or not value:
        v.fail("vehicle", f"must be 'default' or a path, got {_type_name(value)} {value!r}")
        return None
    if value == "default":
        return value
    path = Path(value).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if not path.is_file():
        v.fail("vehicle", f"no such vehicle file: {path}")
        return None
    return str(path.resolve())


def parse_scenario(data, source="<string>", base_dir=None, gait_names=None):
    """Validate a scenario given as plain data and return a :class:`Scenario`.

    Parameters
    ----------
    data : dict
        The scenario mapping (as loaded from YAML).
    source : str
        Name used in messages.
    base_dir : str or path-like, optional
        Directory that relative vehicle paths are resolved against (the scenario's own
        directory when loaded from a file); the working directory if None.
    gait_names : sequence of str, optional
        Accepted gait names; default: the control core's, else :data:`GAIT_NAMES`.

    Raises
    ------
    ScenarioError
        Listing every problem found, each with its key.
    """
    v = _Validator(source)
    if data is None:
        data = {}
    node = v.mapping(data, "", _TOP_KEYS, required=("model",))
    if node is None:
        v.raise_if_any()
    if gait_names is None:
        gait_names = available_gaits()
    out = {"source": source}
    if "model" in node:
        out["model"] = v.choice(node["model"], "model", MODELS)
    if "duration" in node:
        out["duration"] = v.number(node["duration"], "duration", 0.0, MAX_DURATION,
                                   low_open=True)
    if "dt" in node:
        out["dt"] = v.number(node["dt"], "dt", 0.0, MAX_DT, low_open=True)
    if "vehicle" in node:
        out["vehicle"] = _resolve_vehicle(v, node["vehicle"], base_dir)
    if "initial" in node:
        out["initial"] = _parse_initial(v, node["initial"])
    if "joints" in node:
        out["joints"] = _parse_joints(v, node["joints"])
    if "thrust" in node:
        out["thrust"] = _parse_thrust(v, node["thrust"])
    if "forces" in node:
        out["forces"] = _parse_forces(v, node["forces"])
    if "gait" in node:
        out["gait"] = _parse_gait(v, node["gait"], tuple(gait_names))
    if "controllers" in node:
        controllers = v.mapping(node["controllers"], "controllers", ("depth", "heading"))
        if controllers is not None:
            if "depth" in controllers:
                out["depth"] = _parse_depth(v, controllers["depth"])
            if "heading" in controllers:
                out["heading"] = _parse_heading(v, controllers["heading"])
    if "sensors" in node:
        out["sensors"] = _parse_sensors(v, node["sensors"])
    v.raise_if_any()
    for name, loop_class in (("depth", "DepthController"), ("heading", "HeadingController")):
        if out.get(name) is not None and out[name].output_sign is None:
            out[name] = replace(out[name], output_sign=controller_default(
                loop_class, "output_sign", -1.0))
    scenario = Scenario(**{k: x for k, x in out.items() if x is not None})
    _check_consistency(v, scenario, node)
    v.raise_if_any()
    return scenario


def _check_consistency(v, s, node):
    """Cross-key rules (the model's capabilities, open loop versus closed loop)."""
    if s.thrust is not None and s.model != "simplified":
        v.fail("thrust", f"only the simplified model takes a thrust (model is {s.model!r}); "
               "the full and planar models are propelled by their tail joints")
    if s.model == "simplified":
        for name in TAIL_JOINTS:
            if s.joints[name].peak > 0.0:
                v.fail(_key("joints", name), "the simplified model has no tail joints (its "
                       "tail is replaced by 'thrust'); remove this entry")
        if s.gait is not None:
            v.fail("gait", "the simplified model has no tail to run a gait; use 'thrust'")
    if s.model == "planar" and s.depth is not None:
        v.fail("controllers.depth", "the planar model has no depth; use model: full")
    if "controllers" in node and not s.closed_loop:
        v.fail("controllers", "must configure 'depth' and/or 'heading'")
    if s.closed_loop and s.gait is None:
        v.fail("gait", "required when controllers are configured (the controllers update "
               "once per gait cycle)")
    if s.gait is not None:
        for name in TAIL_JOINTS:
            if s.joints[name].peak > 0.0:
                v.fail(_key("joints", name), "the gait drives the tail joints; remove this "
                       "input or the gait")
    if s.depth is not None:
        for name in FIN_JOINTS:
            if s.joints[name].peak > 0.0:
                v.fail(_key("joints", name), "the depth controller drives the pectoral fins; "
                       "remove this input or the controller")
    if s.initial.joints is None:
        return
    for name, angle in zip(JOINT_NAMES, s.initial.joints, strict=True):
        if s.model == "simplified" and name in TAIL_JOINTS and angle != 0.0:
            v.fail("initial.joints", "the simplified model has no tail joints; give 0")


def controller_default(class_name, parameter, fallback):
    """Return a keyword default of a fish_control controller class, or ``fallback``.

    Parameters
    ----------
    class_name : str
        ``"DepthController"`` or ``"HeadingController"``.
    parameter : str
        Keyword argument of its constructor, e.g. ``"output_sign"``.
    fallback : float
        Value used when the control core cannot be imported.
    """
    try:
        from fish_control.core import controllers
    except ImportError:
        return fallback
    default = inspect.signature(getattr(controllers, class_name)).parameters[parameter].default
    return float(default)


def available_gaits():
    """Return the closed-loop tail gaits: fish_control factories taking a1, a2 and w.

    Falls back to :data:`GAIT_NAMES` when the control core cannot be imported.
    """
    try:
        from fish_control.core.gaits import GAIT_FACTORIES
    except ImportError:  # the control core is optional for open-loop runs
        return GAIT_NAMES
    names = []
    for name, factory in GAIT_FACTORIES.items():
        parameters = inspect.signature(factory).parameters
        if all(p in parameters for p in ("a1", "a2", "w")):
            names.append(name)
    return tuple(names)


class _UniqueKeyLoader(yaml.SafeLoader):
    """Safe YAML loader that rejects duplicate keys."""


def _construct_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            continue
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (first at line {seen[key] + 1})",
                key_node.start_mark)
        seen[key] = key_node.start_mark.line
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_mapping)


def read_yaml(text, source="<string>"):
    """Parse YAML text (safe loader, duplicate keys rejected).

    Raises
    ------
    ScenarioError
        On a syntax error, with the line and column.
    """
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(error, "problem", None) or str(error)
        raise ScenarioError([("", f"invalid YAML: {where}{problem}")], source) from None


def apply_overrides(data, overrides, source="<string>"):
    """Set ``key.sub=value`` overrides (values parsed as YAML) in a scenario mapping.

    Parameters
    ----------
    data : dict
        Scenario mapping, modified in place and returned.
    overrides : iterable of str
        ``"duration=2"``, ``"initial.position=[0, 0, -2]"``, ``"joints.caudal.bias=0.1"``.
    """
    problems = []
    data = {} if data is None else data
    for item in overrides:
        if "=" not in item:
            problems.append(("", f"override {item!r} must be KEY=VALUE"))
            continue
        key, text = item.split("=", 1)
        parts = key.strip().split(".")
        if not all(parts):
            problems.append(("", f"override {item!r}: bad key"))
            continue
        try:
            value = read_yaml(text, source)
        except ScenarioError as error:
            problems.append((key, error.problems[0][1]))
            continue
        node = data
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                node[part] = {}
            node = node[part]
        node[parts[-1]] = value
    if problems:
        raise ScenarioError(problems, source)
    return data


def load_scenario(path, overrides=(), gait_names=None):
    """Load and validate a scenario file.

    Parameters
    ----------
    path : str or path-like
        YAML file.
    overrides : iterable of str
        ``KEY=VALUE`` overrides applied before validation (see :func:`apply_overrides`).

    Raises
    ------
    ScenarioError
        If the file cannot be read or parsed, or any key is invalid.
    """
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ScenarioError([("", f"cannot read scenario: {error.strerror}")], source) from None
    data = read_yaml(text, source)
    if overrides:
        if data is not None and not isinstance(data, dict):
            raise ScenarioError([("", "the scenario must be a mapping")], source)
        data = apply_overrides(data, overrides, source)
    return parse_scenario(data, source=source, base_dir=path.parent, gait_names=gait_names)
