"""What a lab test declares (`LabTest`), and the plates and measures it loads a specimen
with (`Setup`, `Plate`).

A lab test is a module of this package holding one `LabTest`: its name and labels, the
spec fields only it uses and their defaults, its refusals, its specimen's shape (and
notch), its plates and their control, its curve columns, its results and the headline
result a table shows. The registry (`mesocrete.labtests.REGISTRY`) is what the spec, the
geometry, the solver, the CLI, the studies, the report and the service ask.

Every test is displacement controlled by one number, the control displacement c (mm):
each driven plate moves by c·drive (its (u, v, θ) per unit c), the other plates stay
fixed, except a servo plate, which is pushed with a force that holds servo_ratio·R. The
control reaction R = −Σ drive·(force of the springs on the plate) is the force that does
work on c; the curve's stress is R / stress_area and its strain c / strain_length.

A plate touches the boundary edges of one side of the mesh; a strip (support, loading
head, bearing strip of width w centred at x_s: `x_range`) only the edges nearest x_s
until their length reaches w (geometry/plates.py). Nothing here imports the mechanics or
the geometry: a plate names its side and its contact law by name.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..spec import SpecimenSpec

ROLE_FIXED, ROLE_DRIVEN, ROLE_SERVO = "fixed", "driven", "servo"
#: A driven plate's motion per unit control: down and up.
DOWN, UP = (0.0, -1.0, 0.0), (0.0, 1.0, 0.0)

#: A plate's contact with the specimen: 'bonded' (no slip, compression only), 'friction'
#: (Coulomb, compression only) or 'elastic' (glued: carries tension too).
CONTACTS = ("bonded", "friction", "elastic")


@dataclass(frozen=True)
class Plate:
    name: str
    role: str                        # ROLE_FIXED, ROLE_DRIVEN or ROLE_SERVO
    side: str                        # mesh side it touches (geometry.mesh.SIDE_NAMES)
    normal: tuple[float, float]      # contact normal, specimen → plate
    contact: str                     # one of CONTACTS
    friction: float                  # μ of a friction contact
    drive: tuple[float, float, float] = (0.0, 0.0, 0.0)  # (u, v, θ) per unit control
    x_range: tuple[float, float] | None = None           # only edges with midpoint x here
    half_plane: int = 0              # disc strips: +1 upper half, −1 lower half, 0 all


@dataclass(frozen=True)
class Setup:
    test: str
    plates: tuple[Plate, ...]
    stress_area: float               # nominal stress = R / stress_area (mm²)
    strain_length: float             # nominal strain = c / strain_length (mm)
    servo_ratio: float = 0.0         # servo force = servo_ratio · R
    notes: dict = field(default_factory=dict)

    def index(self, role: str) -> list[int]:
        return [k for k, plate in enumerate(self.plates) if plate.role == role]


def spec_contact(spec: "SpecimenSpec") -> str:
    """The contact of the spec's plates (plates.restraint)."""
    return "bonded" if spec.plates.restraint == "bonded" else "friction"


#: The contact normal (specimen → plate) of a plate on each side of a rectangle.
NORMALS = {"bottom": (0.0, -1.0), "top": (0.0, 1.0), "left": (-1.0, 0.0), "right": (1.0, 0.0)}


@dataclass(frozen=True)
class PlateRule:
    """A plate as a test declares it, for its setup and for the form's sketch: on `side`
    (a disc's strips: side 'round' and the half they touch, −1 lower, +1 upper); the
    whole side, or (`strip` = (a, b)) a strip of width geometry.bearing_width_mm centred
    at x = a·width_mm + b·span_mm; contact 'spec' is the spec's restraint, friction None
    its friction_coefficient; `part` names it in the sketch."""

    name: str
    part: str
    role: str
    side: str
    contact: str = "spec"
    friction: float | None = None
    drive: tuple[float, float, float] = (0.0, 0.0, 0.0)
    strip: tuple[float, float] | None = None
    half_plane: int = 0

    @property
    def normal(self) -> tuple[float, float]:
        return (0.0, float(self.half_plane)) if self.side == "round" else NORMALS[self.side]

    def plate(self, spec: "SpecimenSpec") -> Plate:
        g = spec.geometry
        x_range = None
        if self.strip is not None:
            a, b = self.strip
            centre = a * g.width_mm + b * g.span_mm if b else a * g.width_mm
            half = 0.5 * g.bearing_width_mm
            x_range = (centre - half, centre + half)
        contact = spec_contact(spec) if self.contact == "spec" else self.contact
        friction = spec.plates.friction_coefficient if self.friction is None else self.friction
        return Plate(self.name, self.role, self.side, self.normal, contact, friction,
                     drive=self.drive, x_range=x_range, half_plane=self.half_plane)

    def describe(self) -> dict:
        """As the sketch draws it: `pull` where the plate moves away from the specimen."""
        normal = self.normal
        return {"name": self.name, "part": self.part, "role": self.role, "side": self.side,
                "half_plane": self.half_plane, "strip": list(self.strip) if self.strip else None,
                "drive": list(self.drive[:2]),
                "pull": self.drive[0] * normal[0] + self.drive[1] * normal[1] > 0}


def plates_of(spec: "SpecimenSpec", rules: tuple[PlateRule, ...]) -> tuple[Plate, ...]:
    return tuple(rule.plate(spec) for rule in rules)


def stress_strain_view(**view) -> dict:
    """A curve view of the pages (x and y columns, titles, names): stress against strain
    unless `view` says otherwise."""
    return {"id": "stress-strain", "label": "Stress–strain", "x": "strain", "y": "stress_mpa",
            **view}


def volumetric_view(first: str, cylinder_name: str = "cylinder ε_ax + 2ε_lat") -> dict:
    """The curve view of both volumetric strains against the axial strain: `first`
    ("volumetric_strain" or "volumetric_strain_cylinder") as its curve, the other beside."""
    names = {"volumetric_strain": "2D area ε_lat − ε_ax",
             "volumetric_strain_cylinder": cylinder_name}
    (other,) = (column for column in names if column != first)
    return {"id": "volumetric", "label": "Volumetric strain",
            "title": "Volumetric strain–axial strain", "x": "strain", "y": first,
            "xTitle": "Axial strain (−)", "yTitle": "Volumetric strain (−, compaction negative)",
            "name": names[first], "xUnit": "−", "yUnit": "−",
            "extra": [{"y": other, "name": names[other]}]}


@dataclass(frozen=True)
class Default:
    """A default the test fills where the input leaves `path` out: `value`, or
    factor × (the value of `source`) / divisor (mm). Written into the spec before it is
    validated, so that its canonical JSON states it. `absent_only`: fill only where the
    input has no key at all (an explicit null is left for the field to refuse); `tied`:
    the field must equal its derived value (the form holds it)."""

    path: str
    value: Any = None
    source: str | None = None
    factor: float = 1.0
    divisor: float = 1.0
    absent_only: bool = False
    tied: bool = False

    def describe(self) -> dict:
        """The rule as the service serves it (GET /api/tests)."""
        if self.source is None:
            return {"field": self.path, "value": self.value, "tied": self.tied}
        return {"field": self.path, "source": self.source, "factor": self.factor,
                "divisor": self.divisor, "tied": self.tied}


@dataclass(frozen=True)
class Requirement:
    """A value the test needs in a field every test has (its default there too)."""

    path: str
    value: Any
    reason: str                      # the refusal's message where the spec differs


@dataclass(frozen=True)
class Result:
    """A summary field of the test's own: key, label and unit as the pages show them."""

    key: str
    label: str
    unit: str


@dataclass(frozen=True)
class SuiteEntry:
    """An entry of the lab suite (studies/lab_suite.py): its name, the preset it runs and
    the label the pages give it."""

    name: str
    preset: str
    label: str


def validation_row(quantity: str, model: float | None, reference: float | None, source: str,
                   note: str = "") -> dict:
    """A row of the lab suite's validation table: a result beside what it should be near."""
    ratio = model / reference if model is not None and reference else None
    return {"quantity": quantity, "model": model, "reference": reference, "ratio": ratio,
            "source": source, "note": note}


def _no_check(spec: "SpecimenSpec") -> None:
    return None


def _no_validation(runs: Mapping[str, Any], name: str) -> list[dict]:
    return []


@dataclass(frozen=True)
class LabTest:
    name: str                        # loading.test
    label: str                       # as the pages name it ("direct tension")
    title: str                       # as a figure titles it ("Direct tension")
    description: str                 # one line: the specimen and its plates
    setup: Callable[["SpecimenSpec"], Setup]
    plates: tuple[PlateRule, ...]    # what setup() loads the specimen with
    results: Callable[..., dict]     # (spec, curve, reference_strength) -> summary fields
    result_rows: tuple[Result, ...]  # what `results` returns, as the pages show it
    headline: tuple[str, str]        # (summary key, label) of the one result a table shows
    printed: tuple[tuple[str, str], ...]  # (summary key, label) `mesocrete run` prints
    #: (x column, x title, y column, y title) of the report's curve, and the extra y
    #: columns the lab figure draws beside it: (column, name)
    report_axes: tuple[str, str, str, str]
    suite: tuple[SuiteEntry, ...]
    #: the curves the pages offer, the first the default: x and y columns, titles, names,
    #: units and extra y columns ({y, name})
    curve_views: tuple[dict, ...]
    #: the spec fields (dotted paths) only some tests use, that this test uses
    fields: tuple[str, ...] = ()
    #: the form's names of the geometry fields where this test reads them differently
    field_labels: Mapping[str, str] = field(default_factory=dict)
    defaults: tuple[Default, ...] = ()
    requirements: tuple[Requirement, ...] = ()
    check: Callable[["SpecimenSpec"], None] = _no_check   # raises ValueError
    controls: tuple[str, ...] = ("displacement",)         # loading.control values taken
    shape: str = "rectangle"         # "rectangle", or "disc" (diameter width_mm)
    #: (x, depth) of the notch cut from the bottom face (mm), or None
    notch: Callable[["SpecimenSpec"], tuple[float, float] | None] = lambda spec: None
    curve_columns: tuple[str, ...] = ()   # the curve columns only some tests have
    report_extra: tuple[tuple[str, str], ...] = ()
    #: why the implicit method cannot run this test (None: it can)
    implicit_refusal: str | None = None
    #: whether solver.method 'auto' gives its peak and full curve to the rate method: for
    #: every spec of the test, or (a function of the spec) for those where it wins
    auto_rate: bool | Callable[["SpecimenSpec"], bool] = False
    #: (suite runs by entry name, this entry's name) -> the validation table's rows of this
    #: entry's run (studies/lab_suite.py): its results against independent references
    validation: Callable[[Mapping[str, Any], str], list[dict]] = _no_validation
    #: the spec of the reference run `results` needs (the biaxial test's uniaxial
    #: strength), or None
    reference: Callable[["SpecimenSpec"], "SpecimenSpec | None"] = lambda spec: None

    def auto_rate_for(self, spec: "SpecimenSpec") -> bool:
        """Whether 'auto' runs this spec's peak or full curve by the rate method."""
        return bool(self.auto_rate(spec) if callable(self.auto_rate) else self.auto_rate)

    def describe(self) -> dict:
        """The test as the service serves it (GET /api/tests): JSON-able."""
        return {
            "name": self.name, "label": self.label, "title": self.title,
            "description": self.description,
            "fields": list(self.fields) + (["loading.control"] if len(self.controls) > 1
                                           else []),
            "field_labels": dict(self.field_labels),
            "defaults": [default.describe() for default in self.defaults],
            "requirements": [{"field": r.path, "value": r.value, "reason": r.reason}
                             for r in self.requirements],
            "controls": list(self.controls), "shape": self.shape,
            "plates": [plate.describe() for plate in self.plates],
            "curve_views": [dict(view) for view in self.curve_views],
            "implicit": self.implicit_refusal is None,
            "curve_columns": list(self.curve_columns),
            "results": [{"key": r.key, "label": r.label, "unit": r.unit}
                        for r in self.result_rows],
            "headline": {"key": self.headline[0], "label": self.headline[1]},
            "suite": [{"name": e.name, "preset": e.preset, "label": e.label}
                      for e in self.suite],
        }
