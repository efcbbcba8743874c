"""The sweep file (docs/sweeps.md): readings ("variants") crossed with the values of one
swept parameter and the seeds, on a base scene; read and checked by :func:`load_spec`
before anything runs.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field

from .. import catalogue
from ..analysis.late import DEFAULT_WINDOW
from ..scene import Scene, SceneError
from .jobs import InvalidJob, Job

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["SPEC_KEYS", "Variant", "SweepSpec", "load_spec"]

SPEC_KEYS = (
    "base",
    "parameter",
    "values",
    "seeds",
    "duration",
    "sample_interval",
    "window",
    "window_time",
    "output",
    "prefix",
    "runs",
    "workers",
    "scheduler",
    "outer_width",
    "scene",
    "variants",
    "description",
    "checkpoint_wall",
    "side",
    "reference",
)
SIDES = ("left", "right")
_NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")


@dataclass(frozen=True)
class Variant:
    """A named reading: a set of scene changes ``{section: {field: value}}`` applied to
    the base scene (after the sweep's common ``scene`` changes). ``side``: the arm
    ("left" or "right") its report signs Delta y towards (e.g. the wider chamber), or
    None (the sweep's ``side``, if any)."""

    name: str
    changes: dict
    description: str = ""
    side: str | None = None
    seeds: tuple | None = None  # its own seeds (more for a point that needs them), else the sweep's

    @property
    def changes_text(self) -> str:
        """The changes as one line of TOML-like text: ``walls.model = "soft"; ...``."""
        parts = []
        for section, fields_ in self.changes.items():
            for key, value in fields_.items():
                v = (
                    f'"{value}"'
                    if isinstance(value, str)
                    else repr(value).lower()
                    if isinstance(value, bool)
                    else repr(value)
                )
                parts.append(f"{section}.{key} = {v}")
        return "; ".join(parts) if parts else "(none)"


@dataclass(frozen=True)
class SweepSpec:
    """A sweep read from TOML (docs/sweeps.md): the ``base`` scene with the common
    ``scene`` changes, the ``variants`` (named readings; one unnamed "base" variant
    when the file has none) crossed with the swept ``parameter``'s ``values`` (if
    any) and the ``seeds``; run ``duration`` and ``sample_interval`` (t0); the
    saturation window (``window`` fraction or ``window_time`` t0); where results go
    (``output``, file-name ``prefix``, run files under ``runs``); where to run
    (``workers``, ``scheduler``)."""

    base: Scene
    base_name: str
    parameter: str | None
    values: tuple
    seeds: tuple
    duration: float
    sample_interval: float
    window: float
    output: str
    workers: int | None
    scheduler: str | None
    outer_width: str
    text: str = ""
    variants: tuple = ()
    window_time: float | None = None
    prefix: str = ""
    runs: str = ""
    description: str = ""
    common: dict = field(default_factory=dict)
    runs_explicit: bool = False
    checkpoint_wall: float = 60.0
    side: str | None = None
    reference: tuple | None = None  # (value in d, label): a line the figure draws

    def side_of(self, variant: Variant) -> str | None:
        """The arm a variant's report signs Delta y towards (its own, else the sweep's)."""
        return variant.side or self.side

    @property
    def has_sides(self) -> bool:
        """True when some reading names a side (the report then has the side columns)."""
        return any(self.side_of(v) for v in self._variants())

    def with_output(self, output: str) -> SweepSpec:
        """The same sweep writing into ``output`` (its run files too, unless the file
        named a ``runs`` folder of its own)."""
        import dataclasses

        runs = self.runs if self.runs_explicit else os.path.join(output, "runs")
        return dataclasses.replace(self, output=output, runs=runs)

    @property
    def named_variants(self) -> bool:
        """True when the file lists readings (otherwise one implicit "base" variant)."""
        return bool(self.variants) and self.variants[0].name != ""

    def _variants(self) -> tuple:
        return self.variants or (Variant("", {}),)

    def seeds_of(self, variant: Variant) -> tuple:
        """The seeds a variant runs: its own ``seeds`` if it names them, else the sweep's."""
        return variant.seeds if variant.seeds is not None else self.seeds

    def scene_for(self, value=None, variant: Variant | None = None) -> Scene:
        scene = self.base
        if variant is not None and variant.changes:
            try:
                scene = scene.replace(**variant.changes)
            except (SceneError, TypeError) as exc:
                raise SceneError(f"variant {variant.name!r}: {exc}") from None
        if self.parameter is None:
            return scene
        return _point_scene(scene, self.parameter, value, self.outer_width)

    def points(self) -> list[tuple]:
        """(variant, value) of every point, in file order (value None without a
        parameter)."""
        values = self.values if self.parameter is not None else (None,)
        return [(v, x) for v in self._variants() for x in values]

    def run_path(self, variant: Variant, value, seed: int) -> str:
        parts = [self.runs]
        if variant.name:
            parts.append(variant.name)
        if self.parameter is not None:
            parts.append(f"{self.parameter}={value!r}")
        parts.append(f"seed{seed}.h5")
        return os.path.join(*parts)

    def jobs(self, files: bool = False) -> list[Job]:
        """Every valid job, in order (variants, then values, then seeds). ``files``:
        each job writes its run file under ``runs`` (resumable)."""
        return [j for j in self.job_table(files) if isinstance(j, Job)]

    def job_table(self, files: bool = True) -> list:
        """Every (variant, value, seed) of the sweep, in order: a Job, or for a variant
        whose scene does not validate, an ``InvalidJob`` with the reason."""
        out = []
        for variant, value in self.points():
            tags = (("variant", variant.name),)
            if self.parameter is not None:
                tags += ((self.parameter, float(value)),)
            try:
                scene = self.scene_for(value, variant)
            except SceneError as exc:
                seeds = self.seeds_of(variant)
                out += [InvalidJob(tags=tags, seed=s, error=str(exc)) for s in seeds]
                continue
            for s in self.seeds_of(variant):
                out.append(
                    Job(
                        scene,
                        seed=s,
                        duration=self.duration,
                        sample_interval=self.sample_interval,
                        window=self.window,
                        window_time=self.window_time,
                        tags=tags,
                        path=self.run_path(variant, value, s) if files else None,
                        checkpoint_wall=self.checkpoint_wall,
                    )
                )
        return out


def first_invalid(jobs) -> list:
    """One InvalidJob per reading (its first seed) of a job table, in the table's order:
    what a command warns about once per reading."""
    seen = {}
    for j in jobs:
        if isinstance(j, InvalidJob):
            seen.setdefault(j.tags, j)
    return list(seen.values())


def _point_scene(base: Scene, parameter: str, value, outer_width: str) -> Scene:
    if "." in parameter:
        section, name = parameter.split(".", 1)
        change = {section: {name: value}}
    else:
        change = {parameter: value}
    if outer_width != "keep":
        rule = catalogue.width_rule(outer_width)
        change = {"container": {"d_t": float(value), "L_x": rule(float(value))}}
    try:
        return base.replace(**change)
    except SceneError as exc:
        raise SceneError(f"{parameter} = {value!r}: {exc}") from None


def _changes_table(path: str, where: str, table) -> dict:
    """A table of scene changes {section: {field: value}} (checked for shape here; the
    fields themselves are checked when the scene is built)."""
    if not isinstance(table, dict):
        raise SceneError(f"{path}: {where} must be a table of scene sections")
    out = {}
    for section, fields_ in table.items():
        if not isinstance(fields_, dict):
            raise SceneError(
                f"{path}: {where}.{section} must be a table of fields "
                f'(e.g. {where}.walls = {{ model = "soft" }})'
            )
        out[section] = dict(fields_)
    return out


def load_spec(path: str | os.PathLike, text: str | None = None) -> SweepSpec:
    """Read and check a sweep TOML file; every scene of the sweep is built (and so
    validated) here, before anything runs: a bad key, value or common change is an
    error; a variant whose scene does not validate is kept as an invalid point
    (reported in the summary, the rest still runs). Relative paths are relative to
    the file. ``text``: the file's text, read as if it were the file at ``path``
    (which then need not exist; ``utube figure`` builds its sweep this way)."""
    path = os.fspath(path)
    if text is None:
        with open(path, "rb") as fh:
            text = fh.read().decode("utf-8")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    check = _Checker(path)
    _check_keys(check, data)
    base_name, base = _base_scene(check, data)
    common = _changes_table(path, "scene", data.get("scene", {}))
    if common:
        try:
            base = base.replace(**common)
        except (SceneError, TypeError) as exc:
            raise SceneError(f"{path}: [scene]: {exc}") from None
    parameter, values, outer = _swept(check, data)
    duration, interval, window, window_time = _times(check, data, base)
    spec = SweepSpec(
        base=base,
        base_name=base_name,
        parameter=parameter,
        values=values,
        seeds=_seeds(check, data.get("seeds", 1)),
        duration=duration,
        sample_interval=interval,
        window=window,
        outer_width=outer,
        text=text,
        variants=_variants(check, data.get("variants")),
        window_time=window_time,
        description=_string(check, data, "description"),
        side=_side(check, "side", data.get("side")),
        reference=_reference(check, data.get("reference")),
        common=common,
        **_where(check, data),
    )
    return _check_points(spec, path)


class _Checker:
    """The one way a sweep file's value is refused: its path, key, value, what is allowed."""

    def __init__(self, path: str):
        self.path = path
        self.here = os.path.dirname(os.path.abspath(path))

    def fail(self, key, value, allowed):
        raise SceneError(f"{self.path}: {key} = {value!r} is invalid: {allowed}")

    def number(self, key, value, ok, allowed) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not ok(value):
            self.fail(key, value, allowed)
        return float(value)


def _check_keys(check: _Checker, data: dict) -> None:
    path = check.path
    for key in data:
        if key not in SPEC_KEYS:
            raise SceneError(f"{path}: unknown key {key!r}; the keys are " + ", ".join(SPEC_KEYS))
    required = ("base",) if "variants" in data else ("base", "parameter", "values")
    for key in required:
        if key not in data:
            raise SceneError(
                f"{path}: {key} is missing (the required keys are " + ", ".join(required) + ")"
            )
    if ("parameter" in data) != ("values" in data):
        raise SceneError(f"{path}: parameter and values go together")


def _base_scene(check: _Checker, data: dict) -> tuple[str, Scene]:
    """The base: a preset of the catalogue or a scene TOML file beside the sweep file."""
    name = data["base"]
    allowed = "must be a preset name (" + ", ".join(catalogue.names()) + ") or the path of "
    if not isinstance(name, str):
        check.fail("base", name, allowed + "a scene TOML file")
    if name in catalogue.names():
        return name, catalogue.get(name)
    scene_path = os.path.join(check.here, name)
    if not os.path.exists(scene_path):
        check.fail("base", name, allowed + "an existing scene TOML file")
    return name, Scene.from_toml(scene_path)


def _swept(check: _Checker, data: dict) -> tuple[str | None, tuple, str]:
    """(parameter, values, outer_width) of a parameter sweep (None, (), ... without one)."""
    parameter = data.get("parameter")
    values = data.get("values", [])
    if parameter is not None:
        if not isinstance(parameter, str) or not parameter:
            check.fail(
                "parameter", parameter, "must be a scene field name such as 'd_t' or 'walls.e_w'"
            )
        if (
            not isinstance(values, list)
            or not values
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        ):
            check.fail("values", values, "must be a non-empty list of numbers")
        if len(set(values)) != len(values):
            check.fail("values", values, "must not repeat a value")
    outer = data.get("outer_width", "keep")
    rules = ("keep",) + catalogue.width_rules()
    if outer not in rules:
        check.fail("outer_width", outer, "must be one of " + ", ".join(map(repr, rules)))
    if outer != "keep" and parameter not in ("d_t", "container.d_t"):
        check.fail("outer_width", outer, f"{outer!r} needs parameter = 'd_t'")
    return parameter, tuple(values), outer


def _variants(check: _Checker, table) -> tuple:
    if table is None:
        return ()
    if not isinstance(table, dict) or not table:
        check.fail("variants", table, "must be a table of named readings, [variants.NAME]")
    out = []
    for name, body in table.items():
        if not name or not set(name) <= _NAME_CHARS:
            check.fail(
                f"variants.{name}",
                name,
                "a variant's name may hold letters, digits, '_' and '-' only (it names a "
                "folder of run files; a '.' would nest TOML tables)",
            )
        if not isinstance(body, dict):
            check.fail(f"variants.{name}", body, "must be a table of scene changes")
        body = dict(body)
        desc = body.pop("description", "")
        if not isinstance(desc, str):
            check.fail(f"variants.{name}.description", desc, "must be a string")
        side = _side(check, f"variants.{name}.side", body.pop("side", None))
        seeds = body.pop("seeds", None)
        if seeds is not None:
            seeds = _seeds(check, seeds, f"variants.{name}.seeds")
        changes = _changes_table(check.path, f"variants.{name}", body)
        out.append(Variant(name, changes, desc, side, seeds))
    return tuple(out)


def _side(check: _Checker, key: str, side) -> str | None:
    if side is not None and side not in SIDES:
        check.fail(key, side, "must be 'left' or 'right' (the arm Delta y is signed towards)")
    return side


def _reference(check: _Checker, ref) -> tuple | None:
    """``reference = { value = 11.0, label = "paper: 11 d" }``: a value to draw."""
    if ref is None:
        return None
    if (
        not isinstance(ref, dict)
        or set(ref) != {"value", "label"}
        or isinstance(ref["value"], bool)
        or not isinstance(ref["value"], (int, float))
        or not isinstance(ref["label"], str)
    ):
        check.fail("reference", ref, "must be a table { value = NUMBER (d), label = TEXT }")
    return (float(ref["value"]), ref["label"])


def _seeds(check: _Checker, seeds, key: str = "seeds") -> tuple:
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            check.fail(key, seeds, "must be a count >= 1 or a list of seeds")
        return tuple(range(seeds))
    if isinstance(seeds, list) and seeds and all(isinstance(s, int) and s >= 0 for s in seeds):
        if len(set(seeds)) != len(seeds):
            check.fail(key, seeds, "must not repeat a seed")
        return tuple(seeds)
    check.fail(key, seeds, "must be a count >= 1 or a non-empty list of integers >= 0")


def _times(check: _Checker, data: dict, base: Scene) -> tuple:
    """(duration, sample_interval, window, window_time) in t0 (window: a fraction)."""
    duration = check.number(
        "duration", data.get("duration", base.output.duration), lambda x: x > 0, "must be > 0 (t0)"
    )
    interval = check.number(
        "sample_interval",
        data.get("sample_interval", base.output.sample_interval),
        lambda x: 0 < x <= duration,
        "must be > 0 and <= duration (t0)",
    )
    window = check.number(
        "window", data.get("window", DEFAULT_WINDOW), lambda x: 0 < x <= 1, "must be in (0, 1]"
    )
    window_time = data.get("window_time")
    if window_time is not None:
        window_time = check.number(
            "window_time",
            window_time,
            lambda x: 0 < x <= duration,
            "must be > 0 and <= duration (t0)",
        )
    return duration, interval, window, window_time


def _where(check: _Checker, data: dict) -> dict:
    """Where results go and where the runs run: output, prefix, runs, workers, scheduler,
    checkpoint_wall (the SweepSpec fields of that name)."""
    workers = data.get("workers")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        check.fail("workers", workers, "must be an integer >= 1")
    scheduler = data.get("scheduler")
    if scheduler is not None and not isinstance(scheduler, str):
        check.fail(
            "scheduler", scheduler, "must be a Dask scheduler address such as 'tcp://host:8786'"
        )
    stem = os.path.splitext(os.path.basename(check.path))[0]
    output = data.get("output", f"{stem}-results")
    if not isinstance(output, str) or not output:
        check.fail("output", output, "must be a folder path")
    output = os.path.normpath(os.path.join(check.here, output))
    prefix = data.get("prefix", "")
    if not isinstance(prefix, str) or not set(prefix) <= _NAME_CHARS:
        check.fail("prefix", prefix, "must be a file-name prefix (letters, digits, '_', '-')")
    runs = data.get("runs")
    if runs is not None and (not isinstance(runs, str) or not runs):
        check.fail("runs", runs, "must be a folder path")
    ckpt = check.number(
        "checkpoint_wall",
        data.get("checkpoint_wall", 60.0),
        lambda x: x > 0,
        "must be > 0 (seconds of wall time between a run's checkpoints)",
    )
    return {
        "output": output,
        "prefix": prefix,
        "runs": os.path.join(output, "runs")
        if runs is None
        else os.path.normpath(os.path.join(check.here, runs)),
        "runs_explicit": runs is not None,
        "workers": workers,
        "scheduler": scheduler,
        "checkpoint_wall": ckpt,
    }


def _string(check: _Checker, data: dict, key: str) -> str:
    value = data.get(key, "")
    if not isinstance(value, str):
        check.fail(key, value, "must be a string")
    return value


def _check_points(spec: SweepSpec, path: str) -> SweepSpec:
    """Every swept value must be valid on the base, and some point must have a scene."""
    if spec.parameter is not None:
        for v in spec.values:
            _point_scene(spec.base, spec.parameter, v, spec.outer_width)
    table = spec.job_table(files=False)
    if not any(isinstance(j, Job) for j in table):
        raise SceneError(
            f"{path}: no point of the sweep has a valid scene: " + next(j.error for j in table)
        )
    return spec
