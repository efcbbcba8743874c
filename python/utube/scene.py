"""Scenes: frozen, validated descriptions of one simulation (the public API, README).

A Scene is a set of sections, each a frozen dataclass that checks its own fields;
the Scene checks what involves several sections (grains fit the container, dt below
the stability limit). Every error is a SceneError that names the field, its value
and the allowed range, and is raised before any work starts.

TOML layout: one table per section, keys = field names; unknown tables or keys are
errors; a key left out takes its default; None ("not set") is written by omission.
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib
import tomli_w

from . import physics, timing

__all__ = [
    "SceneError",
    "Container",
    "Grains",
    "Contact",
    "Walls",
    "Drive",
    "Gravity",
    "Integrator",
    "Settle",
    "Output",
    "Air",
    "Scene",
]


class SceneError(ValueError):
    """An invalid scene field: the message names the field and the allowed range."""


def _fail(name: str, value: Any, allowed: str) -> None:
    raise SceneError(f"{name} = {value!r} is invalid: {allowed}")


def _number(
    section: str,
    obj: Any,
    name: str,
    *,
    lo=None,
    hi=None,
    lo_open=False,
    hi_open=False,
    optional=False,
    integer=False,
) -> None:
    value = getattr(obj, name)
    full = f"{section}.{name}"
    if value is None:
        if optional:
            return
        _fail(full, value, "a number is required")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(full, value, "must be a number")
    if integer and (not float(value).is_integer()):
        _fail(full, value, "must be a whole number")
    if not math.isfinite(value):
        _fail(full, value, "must be finite")
    lo_txt = None if lo is None else (f"> {lo}" if lo_open else f">= {lo}")
    hi_txt = None if hi is None else (f"< {hi}" if hi_open else f"<= {hi}")
    rng = " and ".join(t for t in (lo_txt, hi_txt) if t)
    if lo is not None and (value < lo or (lo_open and value == lo)):
        _fail(full, value, f"must be {rng}")
    if hi is not None and (value > hi or (hi_open and value == hi)):
        _fail(full, value, f"must be {rng}")
    if not integer and isinstance(value, int):
        object.__setattr__(obj, name, float(value))
    if integer:
        object.__setattr__(obj, name, int(value))


def _tilt(section: str, obj: Any, name: str) -> None:
    """An angle from the tube's axis (degrees), in (-90, 90); stored as a float."""
    value = getattr(obj, name)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(f"{section}.{name}", value, "must be a number in (-90, 90) degrees")
    if not (math.isfinite(value) and -90.0 < value < 90.0):
        _fail(f"{section}.{name}", value, "must be in (-90, 90) degrees")
    object.__setattr__(obj, name, float(value))


def _choice(section: str, obj: Any, name: str, choices: tuple[str, ...]) -> None:
    value = getattr(obj, name)
    if value not in choices:
        _fail(f"{section}.{name}", value, "must be one of " + ", ".join(repr(c) for c in choices))


def _flag(section: str, obj: Any, name: str) -> None:
    if not isinstance(getattr(obj, name), bool):
        _fail(f"{section}.{name}", getattr(obj, name), "must be true or false")


class _Section:
    """Shared behaviour of the section dataclasses."""

    _name = ""

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class Container(_Section):
    """The container, in units of d (docs/model.md).

    ``kind = "utube"``: outer width L_x, height L_y, arms of width d_t (or ``d_left``
    and ``d_right`` for unequal arms; d_t is the symmetric shorthand), a bottom channel
    of height h_b (default d_t) and a lid closing both arms at L_y (``lid``).
    ``kind = "partitioned_box"``: a closed rectangle [0, L_x] x [0, L_y] split by a
    central wall ``partition_thickness`` thick (default 1 d) that stops ``h_b`` above
    the floor (the gap grains pass through, default 5 d); the chambers' widths
    ``d_left`` and ``d_right`` default to half of what the partition leaves.
    ``kind = "box"``: the rectangle, closed by a lid at L_y unless ``lid = false``.

    ``bottom`` (U-tube): ``"flat"``, the rectangular channel, or ``"round"``, a bend of
    constant width: the outer wall a half circle of radius L_x/2 and the partition's
    bottom one of radius L_x/2 - d_t about (L_x/2, L_x/2), both polylines whose chords
    stay within ``bend_sagitta`` (d) of the circle; the arms begin at y = L_x/2."""

    kind: str = "utube"
    L_x: float = 35.7
    L_y: float = 120.5
    d_t: float = 11.0
    h_b: float | None = None
    lid: bool = True
    bottom: str = "flat"
    bend_sagitta: float = 1e-3
    d_left: float | None = None
    d_right: float | None = None
    partition_thickness: float | None = None
    _name = "container"

    def __post_init__(self):
        s = self._name
        _choice(s, self, "kind", ("utube", "box", "partitioned_box"))
        _number(s, self, "L_x", lo=0, lo_open=True)
        _number(s, self, "L_y", lo=0, lo_open=True)
        _flag(s, self, "lid")
        _choice(s, self, "bottom", ("flat", "round"))
        _number(s, self, "bend_sagitta", lo=0, hi=0.1, lo_open=True)
        for name in ("d_left", "d_right", "partition_thickness"):
            _number(s, self, name, lo=0, lo_open=True, optional=True)
        if self.kind == "box":
            for name in ("d_left", "d_right", "partition_thickness"):
                if getattr(self, name) is not None:
                    _fail(
                        f"{s}.{name}",
                        getattr(self, name),
                        "only used with container.kind = 'utube' or 'partitioned_box'",
                    )
        if self.kind == "utube":
            if self.partition_thickness is not None:
                _fail(
                    f"{s}.partition_thickness",
                    self.partition_thickness,
                    "only used with container.kind = 'partitioned_box' (a U-tube's partition "
                    "is what the arms leave of L_x)",
                )
            if self.d_left is not None and self.d_right is not None:
                _number(s, self, "d_t", lo=0, lo_open=True)  # not used: the arms are given
            else:
                _number(s, self, "d_t", lo=0, hi=self.L_x / 2, lo_open=True, hi_open=True)
            _number(s, self, "h_b", lo=0, hi=self.L_y, lo_open=True, hi_open=True, optional=True)
            if self.bottom == "round":
                if self.h_b is not None:
                    _fail(
                        f"{s}.h_b",
                        self.h_b,
                        "must not be set with container.bottom = 'round' (the bend's width is d_t)",
                    )
                if self.d_left is not None or self.d_right is not None:
                    _fail(
                        f"{s}.d_left" if self.d_left is not None else f"{s}.d_right",
                        self.d_left if self.d_left is not None else self.d_right,
                        "must not be set with container.bottom = 'round' (a round bend has "
                        "arms of one width, d_t)",
                    )
                if not self.L_y > self.L_x / 2:
                    _fail(
                        f"{s}.L_y",
                        self.L_y,
                        f"must be > L_x/2 = {self.L_x / 2:g} with "
                        "container.bottom = 'round' (the bend is a half circle of radius L_x/2)",
                    )
        elif self.bottom != "flat":
            _fail(f"{s}.bottom", self.bottom, "must be 'flat' unless container.kind = 'utube'")
        if self.kind == "partitioned_box":
            _number(s, self, "h_b", lo=0, hi=self.L_y, lo_open=True, hi_open=True, optional=True)
            given = [x for x in (self.d_left, self.d_right) if x is not None]
            if (
                len(given) == 2
                and self.partition_thickness is not None
                and not math.isclose(
                    self.d_left + self.d_right + self.partition_thickness, self.L_x
                )
            ):
                _fail(
                    f"{s}.partition_thickness",
                    self.partition_thickness,
                    f"must be L_x - d_left - d_right = "
                    f"{self.L_x - self.d_left - self.d_right:g} (or left out)",
                )
        if self.kind != "box":
            left, right = self.arm_widths
            if not (left > 0 and right > 0 and left + right < self.L_x):
                given = [n for n in ("d_left", "d_right") if getattr(self, n) is not None]
                implied = (
                    ""
                    if len(given) == 2
                    else " (the arms' widths: d_left and d_right as given, else "
                    + ("d_t" if self.kind == "utube" else "from L_x and the partition")
                    + ")"
                )
                raise SceneError(
                    f"{s}.d_left = {left!r} and {s}.d_right = {right!r} are invalid"
                    f"{implied}: each must be > 0 and d_left + d_right = {left + right:g} "
                    f"must be < L_x = {self.L_x:g} (the partition needs a width)"
                )

    @property
    def arm_widths(self) -> tuple[float, float]:
        """(left, right) widths of the arms or chambers (d)."""
        if self.kind == "partitioned_box":
            th = self.partition_thickness
            if self.d_left is not None and self.d_right is not None:
                return self.d_left, self.d_right
            th = 1.0 if th is None else th
            if self.d_left is not None:
                return self.d_left, self.L_x - th - self.d_left
            if self.d_right is not None:
                return self.L_x - th - self.d_right, self.d_right
            return (self.L_x - th) / 2, (self.L_x - th) / 2
        left = self.d_t if self.d_left is None else self.d_left
        right = self.d_t if self.d_right is None else self.d_right
        return left, right

    @property
    def bottom_height(self) -> float:
        """Where the arms begin: h_b (a U-tube's default d_t, a partitioned box's 5 d) for
        a flat bottom, the bend's top L_x/2 for a round one."""
        if self.bottom == "round":
            return self.L_x / 2
        if self.h_b is not None:
            return self.h_b
        return 5.0 if self.kind == "partitioned_box" else self.d_t


@dataclass(frozen=True)
class Grains(_Section):
    """Discs: ``n`` grains (None: as many as fill the container to ``fill_height``),
    areal density ``density`` (m0/d^2; each grain's mass m_i = rho pi d_i^2 / 4),
    filled to ``fill_height`` (d, top of the grains; None: L_y/2), with an initial
    height difference ``height_difference`` (Delta y_0 in d, U-tube only) between the
    arms. ``gap`` is the relative spacing of the fill lattice.

    Sizes: ``size_distribution = "uniform"`` (default) draws
    d_i = diameter (1 + polydispersity U(-1, 1)); ``"gaussian"`` draws d_i from a normal
    distribution of mean ``diameter`` and standard deviation ``size_sigma * diameter``,
    truncated to diameter (1 +- polydispersity) (the bounds). ``polydispersity = 0``
    (default) is one size.

    ``rotation``: the grains turn (default false, as in the paper, which leaves rotation
    out citing Thompson and Grest): each has a spin and the moment of inertia of a
    uniform disc, m d^2/8; tangential forces act at the contact point with the sliding
    velocity there, spins included, and give torques (docs/model.md)."""

    n: int | None = None
    fill_height: float | None = None
    height_difference: float = 0.0
    diameter: float = 1.0
    polydispersity: float = 0.0
    density: float = 1.27
    gap: float = 1e-3
    size_distribution: str = "uniform"
    size_sigma: float | None = None
    rotation: bool = False
    _name = "grains"

    def __post_init__(self):
        s = self._name
        _number(s, self, "n", lo=1, optional=True, integer=True)
        _number(s, self, "fill_height", lo=0, lo_open=True, optional=True)
        _number(s, self, "height_difference")
        _number(s, self, "diameter", lo=0, lo_open=True)
        _number(s, self, "polydispersity", lo=0, hi=0.5)
        _number(s, self, "density", lo=0, lo_open=True)
        _number(s, self, "gap", lo=0, hi=0.5)
        _choice(s, self, "size_distribution", ("uniform", "gaussian"))
        _flag(s, self, "rotation")
        if self.size_distribution == "gaussian":
            _number(s, self, "size_sigma", lo=0, lo_open=True, hi=0.5)
            if self.polydispersity == 0:
                _fail(
                    f"{s}.polydispersity",
                    self.polydispersity,
                    "must be > 0 with size_distribution = 'gaussian': it bounds the sizes "
                    "to diameter (1 +- polydispersity)",
                )
        elif self.size_sigma is not None:
            _fail(
                f"{s}.size_sigma",
                self.size_sigma,
                "only used with size_distribution = 'gaussian': leave it out",
            )

    @property
    def mass(self) -> float:
        """Mass of a grain of the nominal diameter."""
        return physics.grain_mass(self.density, self.diameter)

    @property
    def max_diameter(self) -> float:
        return self.diameter * (1.0 + self.polydispersity)

    @property
    def min_diameter(self) -> float:
        return self.diameter * (1.0 - self.polydispersity)


@dataclass(frozen=True)
class Contact(_Section):
    """Grain-grain contact law (paper eq. 1): k_n in m0 g/d, gamma_n and gamma_s in
    1/t0, Coulomb coefficient mu. ``dashpot_mass``: the mass the dashpots multiply,
    ``"reduced"`` m_r (eq. 1, default) or ``"grain"`` m (the mass of the paper's own
    t_col and eps_n formulas; 2 m_r for unequal grains, docs/model.md)."""

    k_n: float = 20000.0
    gamma_n: float = 20.0
    gamma_s: float = 20.0
    mu: float = 0.5
    dashpot_mass: str = "reduced"
    _name = "contact"

    def __post_init__(self):
        s = self._name
        _number(s, self, "k_n", lo=0, lo_open=True)
        _number(s, self, "gamma_n", lo=0)
        _number(s, self, "gamma_s", lo=0)
        _number(s, self, "mu", lo=0)
        _choice(s, self, "dashpot_mass", ("reduced", "grain"))

    @property
    def dashpot_factor(self) -> float:
        """The dashpots multiply dashpot_factor * m_r: 1 (reduced) or 2 (grain)."""
        return 2.0 if self.dashpot_mass == "grain" else 1.0


@dataclass(frozen=True)
class Walls(_Section):
    """Grain-wall collisions (docs/model.md quotes the paper beside each reading).

    ``model``: ``"rough"`` (paper: outgoing direction at a uniform random angle in
    [0, pi], speed e_w abs(v)), ``"specular"`` (v_n -> -e_w v_n), or ``"soft"``: walls as
    contacts with the grain law (eq. 1, the wall an infinitely heavy partner, m_r = m_i),
    spring ``k_n`` (m0 g/d; default contact.k_n), normal dashpot set so that a disc's
    normal restitution on the wall is ``e_w``, tangential dashpot ``gamma_s`` (1/t0;
    default contact.gamma_s) capped by ``mu`` abs(F_n) (default contact.mu).

    Hard walls only: ``frame``, the velocity the rule sees, ``"tube"`` (relative to
    the tube, default) or ``"lab"``; ``trigger``, the rule fires ``"approach"`` (only
    while the disc moves into the wall, default) or at every step of ``"contact"``."""

    model: str = "rough"
    e_w: float = 0.9
    frame: str = "tube"
    trigger: str = "approach"
    k_n: float | None = None
    gamma_s: float | None = None
    mu: float | None = None
    _name = "walls"

    def __post_init__(self):
        s = self._name
        _choice(s, self, "model", ("rough", "specular", "soft"))
        _choice(s, self, "frame", ("tube", "lab"))
        _choice(s, self, "trigger", ("approach", "contact"))
        if self.model == "soft":
            _number(s, self, "e_w", lo=0, hi=1, lo_open=True)
            _number(s, self, "k_n", lo=0, lo_open=True, optional=True)
            _number(s, self, "gamma_s", lo=0, optional=True)
            _number(s, self, "mu", lo=0, optional=True)
            for name, default in (("frame", "tube"), ("trigger", "approach")):
                if getattr(self, name) != default:
                    _fail(
                        f"{s}.{name}",
                        getattr(self, name),
                        f"must be {default!r} with walls.model = 'soft' (it reads the hard "
                        "walls' rule; a soft wall is at rest in the tube and always in contact)",
                    )
        else:
            _number(s, self, "e_w", lo=0, hi=1)
            for name in ("k_n", "gamma_s", "mu"):
                if getattr(self, name) is not None:
                    _fail(
                        f"{s}.{name}",
                        getattr(self, name),
                        "only used with walls.model = 'soft': leave it out",
                    )


@dataclass(frozen=True)
class Drive(_Section):
    """Vertical shaking of the tube, displacement amplitude ``amplitude`` (A, in d) at
    angular frequency ``omega`` (w, in 1/t0). ``waveform``: ``"sine"`` (the paper: the
    tube's acceleration is A w^2 sin(w t)), ``"triangular"`` (a triangle wave of
    acceleration of the same phase, peak 12 A w^2 / pi^2; docs/model.md) or ``"none"``.
    In TOML and ``Scene.replace`` the drive may be set by ``Gamma`` (the peak
    acceleration in units of g) instead of ``amplitude``: A = Gamma / w^2 (sine) or
    Gamma pi^2 / (12 w^2) (triangular).

    ``tilt`` (degrees, in (-90, 90), default 0): the tube moves along the unit vector
    (sin tilt, cos tilt), measured from its vertical axis, positive towards the right
    arm (+x); amplitude and Gamma are measured along that direction, and in the tube's
    frame every grain feels the opposite of the tube's acceleration along it; the
    lab-frame wall rule adds the tube's velocity along it (docs/model.md). 0 is the
    paper's purely vertical shaking."""

    waveform: str = "sine"
    amplitude: float = 6.83
    omega: float = 0.49
    tilt: float = 0.0
    _name = "drive"

    def __post_init__(self):
        _choice(self._name, self, "waveform", ("sine", "triangular", "none"))
        _number(self._name, self, "amplitude", lo=0)
        _number(self._name, self, "omega", lo=0)
        _tilt(self._name, self, "tilt")
        if self.waveform != "none":
            for name in ("amplitude", "omega"):
                if getattr(self, name) == 0:
                    _fail(
                        f"{self._name}.{name}",
                        getattr(self, name),
                        f"must be > 0 with drive.waveform = {self.waveform!r} (a zero would "
                        "switch the drive off unseen; for no drive set drive.waveform = 'none')",
                    )

    @staticmethod
    def amplitude_for(Gamma, omega: float, waveform: str) -> float:
        """The displacement amplitude A (d) whose peak acceleration is ``Gamma`` g."""
        if isinstance(Gamma, bool) or not isinstance(Gamma, (int, float)) or not Gamma > 0:
            _fail("drive.Gamma", Gamma, "must be a number > 0 (the peak acceleration in g)")
        if waveform == "none":
            _fail("drive.Gamma", Gamma, "needs drive.waveform = 'sine' or 'triangular'")
        if not (isinstance(omega, (int, float)) and omega > 0):
            _fail("drive.omega", omega, "must be > 0 to set the drive by Gamma")
        f = math.pi**2 / 12.0 if waveform == "triangular" else 1.0
        return float(Gamma) * f / float(omega) ** 2

    @property
    def enabled(self) -> bool:
        return self.waveform != "none" and self.amplitude > 0 and self.omega > 0

    @property
    def Gamma(self) -> float:
        """Dimensionless peak acceleration of the tube (in g = 1): A w^2 for the sine,
        12 A w^2 / pi^2 for the triangular wave; 0 without drive."""
        if not self.enabled:
            return 0.0
        f = 12.0 / math.pi**2 if self.waveform == "triangular" else 1.0
        return f * self.amplitude * self.omega**2


def _drive_from_gamma(section: str, fields_: dict, base: dict | None = None) -> dict:
    """A drive table given by Gamma: its amplitude follows from Gamma, omega and the
    waveform (Drive.amplitude_for). Giving both Gamma and amplitude is an error."""
    if section != "drive" or "Gamma" not in fields_:
        return fields_
    fields_ = dict(fields_)
    gamma = fields_.pop("Gamma")
    if "amplitude" in fields_:
        raise SceneError(
            f"drive.Gamma = {gamma!r} and drive.amplitude = {fields_['amplitude']!r}: "
            "give one of the two, not both"
        )
    merged = {**(base or {}), **fields_}
    fields_["amplitude"] = Drive.amplitude_for(
        gamma, merged.get("omega", Drive.omega), merged.get("waveform", Drive.waveform)
    )
    return fields_


@dataclass(frozen=True)
class Gravity(_Section):
    """Gravity of magnitude ``g``, in units of g (1 = the unit; 0 switches it off),
    along -y, or with ``tilt`` (degrees, in (-90, 90), default 0; a tube that is not
    plumb) along g (sin tilt, -cos tilt): positive tilt pulls towards the right arm
    (+x), the same side a positive ``drive.tilt`` points to (docs/model.md)."""

    g: float = 1.0
    tilt: float = 0.0
    _name = "gravity"

    def __post_init__(self):
        _number(self._name, self, "g", lo=0)
        _tilt(self._name, self, "tilt")


@dataclass(frozen=True)
class Integrator(_Section):
    """Velocity Verlet. Give ``dt`` (t0) or ``dt_over_tcol`` (a fraction of the true
    binary collision time; the dt it gives is snapped down to the nearest 1/k t0, k
    whole, so that durations in whole t0 are whole numbers of steps: ``Scene.dt``),
    not both. The recommended accuracy is ``dt_over_tcol = 0.02`` with
    ``dashpot_velocity = "predicted"`` (docs/performance.md). ``dashpot_velocity``: what the dashpot and
    friction see, the half-step velocity (as LAMMPS) or the predicted full-step one.
    ``skin``: neighbour-list skin (d). ``max_overlap``: a pair overlapping more than
    this fraction of its contact distance stops the run as a blow-up (a healthy bed
    at the paper's parameters peaks near 0.07 when it lands after each flight, see
    docs/output.md). ``check_stability = false`` lets a dt past the explicit
    stability limit through; it exists to provoke a blow-up on purpose (tests,
    demonstrations of the failure handling) and gives garbage otherwise.
    ``precision``: ``"double"``, or ``"mixed"`` (each pair's force computed in float
    from differences of double positions and velocities; the state and all sums stay
    double, see docs/performance.md)."""

    dt: float | None = 1e-4
    dt_over_tcol: float | None = None
    precision: str = "double"
    dashpot_velocity: str = "half_step"
    skin: float = 0.2
    max_overlap: float = 0.5
    check_stability: bool = True
    _name = "integrator"

    def __post_init__(self):
        s = self._name
        if self.dt_over_tcol is not None and self.dt is not None:
            raise SceneError(
                f"integrator.dt = {self.dt!r} and integrator.dt_over_tcol = {self.dt_over_tcol!r}: "
                "give one of the two, not both"
            )
        if self.dt is None and self.dt_over_tcol is None:
            raise SceneError(
                "integrator.dt is not set: give integrator.dt or integrator.dt_over_tcol"
            )
        _number(s, self, "dt", lo=0, lo_open=True, optional=True)
        _number(s, self, "dt_over_tcol", lo=0, hi=1, lo_open=True, optional=True)
        _choice(s, self, "precision", ("double", "mixed"))
        _choice(s, self, "dashpot_velocity", ("half_step", "predicted"))
        _number(s, self, "skin", lo=0, hi=2, lo_open=True)
        _number(s, self, "max_overlap", lo=0, hi=1, lo_open=True, hi_open=True)
        _flag(s, self, "check_stability")


@dataclass(frozen=True)
class Settle(_Section):
    """``Simulation.settle()``: run under plain gravity (no drive) until the kinetic
    energy per grain is below ``ke_per_grain`` (m0 g d), checked every
    ``check_interval`` (t0) but not before ``min_time``, for at most ``max_time``."""

    ke_per_grain: float = 1e-5
    check_interval: float = 0.5
    min_time: float = 1.0
    max_time: float = 200.0
    _name = "settle"

    def __post_init__(self):
        s = self._name
        _number(s, self, "ke_per_grain", lo=0, lo_open=True)
        _number(s, self, "check_interval", lo=0, lo_open=True)
        _number(s, self, "min_time", lo=0)
        _number(s, self, "max_time", lo=0, lo_open=True)


@dataclass(frozen=True)
class Output(_Section):
    """What ``utube run`` does: shake for ``duration`` (t0), sample Delta y every
    ``sample_interval`` (t0), store positions and velocities every
    ``snapshot_interval`` (t0; None: none)."""

    duration: float = 100.0
    sample_interval: float = 1.0
    snapshot_interval: float | None = None
    _name = "output"

    def __post_init__(self):
        s = self._name
        _number(s, self, "duration", lo=0)
        _number(s, self, "sample_interval", lo=0, lo_open=True)
        _number(s, self, "snapshot_interval", lo=0, lo_open=True, optional=True)


@dataclass(frozen=True)
class Air(_Section):
    """Interstitial gas (docs/model.md, "Interstitial air"). ``model``: ``"none"``
    (default: dry grains, as the paper; nothing of the gas runs) or ``"darcy"``: an
    isothermal ideal gas in the container's frame flowing through the grains by
    Darcy's law, with the Carman-Kozeny permeability of the local solid fraction
    (McNamara, Flekkoy and Maloy 2000), pushing each grain by the pressure gradient
    over its volume share.

    The physical scales the dimensionless model needs: ``grain_diameter`` (m, the unit
    d), ``grain_density`` (kg/m^3; default glass), ``viscosity`` (Pa s; default air at
    20 C) and ``pressure`` (the ambient pressure P0, Pa: at open edges of the container
    and at the start). Numerics: ``cell_size`` (the gas grid's spacing, d) and
    ``gas_every`` (a gas step every so many grain steps), set by the error study of
    docs/performance.md. ``coupling``: ``"two_way"`` (default) or ``"one_way"`` (the
    gas follows the grains, its force is computed but not applied: for diagnostics and
    error studies)."""

    model: str = "none"
    grain_diameter: float = 200e-6
    grain_density: float = 2500.0
    viscosity: float = 1.8e-5
    pressure: float = 101325.0
    cell_size: float = 1.0
    gas_every: int = 100
    coupling: str = "two_way"
    _name = "air"

    def __post_init__(self):
        s = self._name
        _choice(s, self, "model", ("none", "darcy"))
        # A continuum gas needs pores far wider than the mean free path (68 nm at 1 atm):
        # grains of at least a micrometre.
        _number(s, self, "grain_diameter", lo=1e-6, hi=0.1)
        _number(s, self, "grain_density", lo=0, hi=25000.0, lo_open=True)
        _number(s, self, "viscosity", lo=0, hi=1e-3, lo_open=True)
        _number(s, self, "pressure", lo=0, hi=1e7, lo_open=True)
        # Cells of at least a grain: finer ones resolve single grains, where a
        # permeability of the local solid fraction means nothing.
        _number(s, self, "cell_size", lo=1.0, hi=10.0)
        _number(s, self, "gas_every", lo=1, hi=100000, integer=True)
        _choice(s, self, "coupling", ("two_way", "one_way"))

    @property
    def enabled(self) -> bool:
        return self.model != "none"


_SECTIONS: dict[str, type] = {
    "container": Container,
    "grains": Grains,
    "contact": Contact,
    "walls": Walls,
    "drive": Drive,
    "gravity": Gravity,
    "integrator": Integrator,
    "settle": Settle,
    "output": Output,
    "air": Air,
}
_ALIASES = {("walls", "restitution"): "e_w"}


def _field_names(cls) -> list[str]:
    return [f.name for f in fields(cls)]


def _section_from_mapping(name: str, data: Any):
    cls = _SECTIONS[name]
    if isinstance(data, cls):
        return data
    if not isinstance(data, Mapping):
        raise SceneError(f"[{name}] must be a table of keys, got {type(data).__name__}")
    known = _field_names(cls)
    kwargs = {}
    data = _drive_from_gamma(name, dict(data))
    for key, value in data.items():
        key = _ALIASES.get((name, key), key)
        if key not in known:
            raise SceneError(
                f"{name}.{key}: unknown key; the keys of [{name}] are " + ", ".join(known)
            )
        kwargs[key] = value
    if cls is Integrator and kwargs.get("dt_over_tcol") is not None and "dt" not in kwargs:
        # dt and dt_over_tcol are alternatives: a table that gives only the fraction of
        # t_col leaves dt unset. to_toml writes such a scene that way, so without this
        # it could not be read back.
        kwargs["dt"] = None
    return cls(**kwargs)


@dataclass(frozen=True)
class Scene:
    """One simulation's full description. Sections: container, grains, contact,
    walls, drive, gravity, integrator, settle, output, air."""

    container: Container = field(default_factory=Container)
    grains: Grains = field(default_factory=Grains)
    contact: Contact = field(default_factory=Contact)
    walls: Walls = field(default_factory=Walls)
    drive: Drive = field(default_factory=Drive)
    gravity: Gravity = field(default_factory=Gravity)
    integrator: Integrator = field(default_factory=Integrator)
    settle: Settle = field(default_factory=Settle)
    output: Output = field(default_factory=Output)
    air: Air = field(default_factory=Air)

    def __post_init__(self):
        for name, cls in _SECTIONS.items():
            value = getattr(self, name)
            if not isinstance(value, cls):
                object.__setattr__(self, name, _section_from_mapping(name, value))
        self._check_fit()
        self._check_time_step()

    # ---- cross-section checks -----------------------------------------------------
    def _check_fit(self) -> None:
        c, g = self.container, self.grains
        d_max = g.max_diameter
        if c.kind in ("utube", "partitioned_box"):
            for name, width in zip(("d_left", "d_right"), c.arm_widths):
                if width <= d_max:
                    field_ = (
                        "container.d_t"
                        if c.kind == "utube" and getattr(c, name) is None
                        else f"container.{name}"
                    )
                    _fail(field_, width, f"must be > the largest grain diameter {d_max:g}")
            if c.bottom_height <= d_max:
                _fail(
                    "container.h_b",
                    c.bottom_height,
                    f"must be > the largest grain diameter {d_max:g} (h_b defaults to d_t)",
                )
        else:
            if min(c.L_x, c.L_y) <= d_max:
                _fail(
                    "container.L_x" if c.L_x <= d_max else "container.L_y",
                    min(c.L_x, c.L_y),
                    f"must be > the largest grain diameter {d_max:g}",
                )
        fill = self.fill_height
        if g.fill_height is not None and not (d_max <= fill <= c.L_y):
            _fail("grains.fill_height", fill, f"must be in [{d_max:g}, L_y = {c.L_y:g}]")
        if c.kind in ("utube", "partitioned_box") and g.n is None and fill <= c.bottom_height:
            _fail(
                "grains.fill_height",
                fill,
                f"must be > h_b = {c.bottom_height:g} so that the arms hold grains",
            )
        if c.kind == "box" and g.height_difference != 0.0:
            _fail(
                "grains.height_difference",
                g.height_difference,
                "must be 0 in a box (it needs two arms or chambers)",
            )
        if g.n is not None:
            # Densest packing of discs is pi/(2 sqrt 3) = 0.9069 of the area.
            area = self.container_area
            cap = int(area * math.pi / (2 * math.sqrt(3)) / (math.pi * g.min_diameter**2 / 4))
            if g.n > cap:
                _fail(
                    "grains.n",
                    g.n,
                    f"must be <= {cap}, the most discs of diameter "
                    f"{g.min_diameter:g} the container's area {area:g} can hold",
                )

    def _check_time_step(self) -> None:
        if not self.integrator.check_stability:
            return
        limit = self.stability_limit
        dt = self.dt
        if dt >= limit:
            which = "integrator.dt" if self.integrator.dt is not None else "integrator.dt_over_tcol"
            value = (
                self.integrator.dt
                if self.integrator.dt is not None
                else self.integrator.dt_over_tcol
            )
            raise SceneError(
                f"{which} = {value!r} gives dt = {dt:.6g} t0, past the explicit stability limit "
                f"{limit:.6g} t0 of k_n = {self.contact.k_n:g}, gamma_n = {self.contact.gamma_n:g}, "
                f"gamma_s = {self.contact.gamma_s:g} for the lightest pair in a packed bed: "
                f"must be < {limit:.6g} t0"
            )

    # ---- derived quantities --------------------------------------------------------
    @property
    def fill_height(self) -> float:
        return (
            self.container.L_y / 2 if self.grains.fill_height is None else self.grains.fill_height
        )

    @property
    def container_area(self) -> float:
        c = self.container
        if c.kind == "utube" and c.bottom == "round":
            r1, r2 = c.L_x / 2, c.L_x / 2 - c.d_t
            return 0.5 * math.pi * (r1**2 - r2**2) + 2 * c.d_t * (c.L_y - c.L_x / 2)
        if c.kind in ("utube", "partitioned_box"):
            h_b = c.bottom_height
            return c.L_x * h_b + sum(c.arm_widths) * (c.L_y - h_b)
        return c.L_x * c.L_y

    @property
    def min_reduced_mass(self) -> float:
        m = physics.grain_mass(self.grains.density, self.grains.min_diameter)
        return m / 2.0

    @property
    def reduced_mass(self) -> float:
        """m_r of two grains of the nominal diameter."""
        return self.grains.mass / 2.0

    @property
    def t_col(self) -> float:
        """True binary collision time of two nominal grains (t0); raises if overdamped.
        With ``contact.dashpot_mass = "grain"`` the relative coordinate's damping rate
        is 2 gamma_n (the dashpot multiplies m = 2 m_r)."""
        c = self.contact
        return physics.contact_time(c.k_n, c.dashpot_factor * c.gamma_n, self.reduced_mass)

    @property
    def dt(self) -> float:
        """The time step (t0): ``integrator.dt`` as given, or from ``dt_over_tcol`` the
        largest 1/k t0 (k whole) not above dt_over_tcol x t_col (``timing.snap_dt``), so
        that durations in whole t0 are whole numbers of steps."""
        i = self.integrator
        if i.dt is not None:
            return i.dt
        try:
            return timing.snap_dt(i.dt_over_tcol * self.t_col)
        except physics.OverdampedError as exc:
            raise SceneError(
                f"integrator.dt_over_tcol cannot be used: {exc}; give integrator.dt"
            ) from None

    @property
    def wall_k_n(self) -> float:
        """Soft walls' spring (m0 g/d): walls.k_n, default contact.k_n."""
        return self.contact.k_n if self.walls.k_n is None else self.walls.k_n

    @property
    def wall_gamma_s(self) -> float:
        """Soft walls' tangential dashpot (1/t0): walls.gamma_s, default contact.gamma_s."""
        return self.contact.gamma_s if self.walls.gamma_s is None else self.walls.gamma_s

    @property
    def wall_mu(self) -> float:
        """Soft walls' Coulomb coefficient: walls.mu, default contact.mu."""
        return self.contact.mu if self.walls.mu is None else self.walls.mu

    @property
    def stability_limit(self) -> float:
        """Explicit limit on dt (t0): the packed-bed pair limit (docs/model.md), with
        the dashpots as ``contact.dashpot_mass`` scales them and, for soft walls, the
        wall's spring and dashpots of the lightest grain added on top."""
        c = self.contact
        f = c.dashpot_factor
        extra = {}
        if self.walls.model == "soft":
            m = physics.grain_mass(self.grains.density, self.grains.min_diameter)
            extra = dict(
                wall_w2=self.wall_k_n / m,
                wall_gamma=physics.soft_wall_gamma_n(self.wall_k_n, self.walls.e_w, m),
                wall_gamma_s=self.wall_gamma_s,
            )
        return physics.stability_limit(
            c.k_n,
            f * c.gamma_n,
            f * c.gamma_s,
            self.min_reduced_mass,
            self.integrator.dashpot_velocity,
            **extra,
        )

    # ---- editing and serialisation ----------------------------------------------------
    def replace(self, **changes) -> Scene:
        """A new scene with changes. Keys are section names (a section object or a
        mapping of its fields to change) or field names unique across sections
        (``scene.replace(d_t=5.5, e_w=0.5)``)."""
        sections = {name: getattr(self, name) for name in _SECTIONS}
        per_section: dict[str, dict] = {}
        for key, value in changes.items():
            if key in _SECTIONS:
                if isinstance(value, Mapping):
                    per_section.setdefault(key, {}).update(value)
                else:
                    sections[key] = _section_from_mapping(key, value)
                continue
            owners = [n for n, cls in _SECTIONS.items() if key in _field_names(cls)]
            owners += [s for (s, alias) in _ALIASES if alias == key]
            if not owners:
                raise SceneError(f"{key}: not a section or field of a Scene")
            if len(owners) > 1:
                raise SceneError(
                    f"{key}: ambiguous, a field of "
                    + " and ".join(owners)
                    + "; pass it as section={...}"
                )
            per_section.setdefault(owners[0], {})[_ALIASES.get((owners[0], key), key)] = value
        for name, upd in per_section.items():
            base = sections[name].to_dict()
            upd = _drive_from_gamma(name, upd, base)
            for key in upd:
                key = _ALIASES.get((name, key), key)
                if key not in base:
                    raise SceneError(
                        f"{name}.{key}: unknown key; the keys of [{name}] are " + ", ".join(base)
                    )
            upd = {_ALIASES.get((name, k), k): v for k, v in upd.items()}
            if name == "integrator":
                # dt and dt_over_tcol are alternatives: setting one clears the other
                # (as a TOML table that gives only one of them does).
                for given, other in (("dt", "dt_over_tcol"), ("dt_over_tcol", "dt")):
                    if upd.get(given) is not None and other not in upd:
                        upd[other] = None
            base.update(upd)
            sections[name] = _SECTIONS[name](**base)
        return Scene(**sections)

    def to_dict(self) -> dict:
        return {name: getattr(self, name).to_dict() for name in _SECTIONS}

    @classmethod
    def from_dict(cls, data: Mapping) -> Scene:
        if not isinstance(data, Mapping):
            raise SceneError("a scene must be a table of sections")
        for name in data:
            if name not in _SECTIONS:
                raise SceneError(
                    f"[{name}]: unknown section; the sections are " + ", ".join(_SECTIONS)
                )
        return cls(**{name: _section_from_mapping(name, value) for name, value in data.items()})

    def to_toml(self, path: str | os.PathLike | None = None) -> str:
        """The scene as TOML text (unset fields omitted); also written to ``path``."""
        data = {
            name: {k: v for k, v in sec.items() if v is not None}
            for name, sec in self.to_dict().items()
        }
        text = tomli_w.dumps(data)
        if path is not None:
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(text)
        return text

    @classmethod
    def from_toml(cls, source: str | os.PathLike) -> Scene:
        """Read a scene from a TOML file path (or from TOML text containing a newline)."""
        if (
            isinstance(source, str)
            and ("\n" in source or "=" in source)
            and not os.path.exists(source)
        ):
            text = source
        else:
            with open(source, "rb") as fh:
                text = fh.read().decode("utf-8")
        try:
            data = tomllib.load(io.BytesIO(text.encode("utf-8")))
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"not valid TOML: {exc}") from None
        return cls.from_dict(data)
