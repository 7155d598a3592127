"""Vehicle descriptions: a TOML file → a validated, fully numeric :class:`VehicleDescription`.

A description names its parameters once (``[parameters]``, each value with its unit and source)
and builds the vehicle from them: bodies, wheelsets with their contact, and connection elements
between points of two bodies (or a body and the track frame). Any number in the structure may be
an expression of parameters (``"geometry.half_pivot_distance + geometry.half_wheelbase"``), so
``--set section.key=value`` changes every place that uses the value. The reference is
``docs/vehicles.md``; the shipped vehicles are in ``railhunt/data/vehicles/``.

Errors are :class:`~railhunt.errors.RailhuntInputError` with one line naming the file, the
item and the problem (unknown key, missing body, an element on a body that does not exist, a
negative mass, a value that is not finite).
"""
from __future__ import annotations

import ast
import copy
import math
import operator
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from railhunt.errors import RailhuntInputError, read_toml
from railhunt.vehicle.units import to_si

AXES = ("x", "y", "z")
COORDINATES = ("x", "y", "z", "roll", "pitch", "yaw")
SIDES = ("left", "right")

# element kinds of a description → their parameters (name: default; None = required)
ELEMENT_KINDS = {
    "spring": {"stiffness": None, "preload": 0.0},
    "damper": {"damping": None},
    "spring_damper": {"stiffness": None, "damping": None, "preload": 0.0},
    "vector_damper": {"damping": None},
    "series_spring_damper": {"stiffness": None, "damping": None},
    "kolsch": {"c_stick": None, "c_slip": None, "friction_force": None, "sharpness": 10.0,
               "clearance_low": -math.inf, "clearance_high": math.inf, "impact_stiffness": 0.0},
    "clearance": {"low": -math.inf, "high": math.inf, "impact_stiffness": None},
    "side_bearer": {"preload": None, "stiffness": None, "travel": None, "damping": 0.0,
                    "friction_coefficient": None, "stick_stiffness": None, "impact_stiffness": None,
                    "sharpness": 10.0},
    "centre_pivot": {"friction_coefficient": None, "radius_roll_pitch": None, "radius_yaw": None,
                     "stick_stiffness": None, "sharpness": 10.0},
    "pendulum": {"support_height": None},
}
#: Element parameters that a physical element cannot have negative (a negative stiffness or damping
#: would feed energy into the vehicle; a preload or a clearance may have either sign).
NON_NEGATIVE = {"stiffness", "damping", "c_stick", "c_slip", "friction_force", "impact_stiffness", "stick_stiffness",
                "friction_coefficient", "radius_roll_pitch", "radius_yaw", "sharpness", "travel"}
_ELEMENT_COMMON = {"name", "kind", "bodies", "at", "points", "direction", "directions", "mirror", "each", "source"}
_BODY_KEYS = {"name", "mass", "inertia", "position", "coordinates", "follows", "each", "source"}
_WHEELSET_KEYS = {"name", "mass", "inertia", "position", "coordinates", "contact", "formulation",
                  "friction_coefficient", "normal_damping", "normal_damping_law", "gyroscopic", "roll_moment_lever",
                  "spin_moment", "shear_modulus", "curve_yaw_lever", "contact_half_distance", "each", "source"}
_CONTACT_KEYS = {
    "profiles": {"name", "kind", "wheel", "rail", "rail_inclination", "gauge", "tape_circle_distance",
                 "wheel_radius", "y_max", "dy", "shear_modulus", "poisson_ratio", "nominal_load",
                 "rigid_spreading_load", "tread_model", "source"},
    "rsgeo": {"name", "kind", "file", "shear_modulus", "poisson_ratio", "nominal_load", "tread_model", "source"},
    "conical": {"name", "kind", "conicity", "wheel_radius", "half_gauge", "f11", "f22", "f23", "f33", "y_max", "dy",
                "nominal_load", "source"},
}
_VEHICLE_KEYS = {"name", "description", "source", "parameters", "gravity", "link_moments", "normal_iterations",
                 "report_speeds", "assessment_speeds", "category", "curve_geometry", "reference"}
#: Values of ``[vehicle] reference``: the published model the description reproduces, whose numbers
#: the report sets beside its own ("seed": the seed paper's Y25 wagon, railhunt.report.seed.SEED).
REFERENCES = ("seed",)
#: Vehicle categories of Prud'homme's limit of the track-shifting force (EN 14363 §7.5: α = 0.85 for
#: freight wagons, 1 for the others); a description without one is a freight wagon (the stricter α).
CATEGORIES = ("freight", "passenger", "locomotive")
_TOP_KEYS = {"vehicle", "parameters", "contact", "body", "wheelset", "element", "flexible_track"}
FORMULATIONS = ("rigid", "elastic", "table_reference")


# --- data classes ---------------------------------------------------------------------------------
@dataclass
class BodySpec:
    name: str
    mass: float                      # [kg]
    inertia: tuple                   # (I_x, I_y, I_z) [kg m²]
    position: tuple                  # centre of mass at rest, track frame [m]
    coordinates: tuple               # free coordinates, in state order
    follows: bool = False            # the remaining coordinates follow from the body's joints
    source: str = ""


@dataclass
class WheelsetSpec(BodySpec):
    contact: str = ""
    formulation: str = "rigid"
    friction_coefficient: float = 0.3
    normal_damping: float = 0.0      # [N s/m] per contact point (elastic)
    normal_damping_law: str = "hunt_crossley"   # or "kelvin_voigt" (elastic; equations §W7)
    gyroscopic: str = "axisymmetric"
    roll_moment_lever: str = "full"
    spin_moment: bool = True
    shear_modulus: float = 8.0e10    # [Pa] (table_reference: creep coefficients G a b C)
    curve_yaw_lever: float = 0.0     # [m] yaw in the contact ψ + lever/R (DYTSI ψ̃ = ψ + τ u2/R, MODEL.md §4)
    contact_half_distance: float = None   # [m] nominal contact point from the centre (None: the table's)


@dataclass
class ElementSpec:
    name: str
    kind: str
    bodies: tuple                    # (a, b); b may be "track"
    points: tuple                    # ((x, y, z) on a, (x, y, z) on b), track frame at rest [m]
    direction: str                   # "x", "y", "z" (or the pivot's axis)
    params: dict                     # SI values
    source: str = ""


@dataclass
class ContactSpec:
    name: str
    kind: str
    values: dict


@dataclass
class VehicleDescription:
    """A vehicle ready to be assembled (:func:`railhunt.vehicle.assembly.assemble`)."""

    name: str
    description: str
    source: str                      # the file it came from
    parameters: dict                 # nested values (SI)
    parameter_kind: str              # "described" (value, unit, source) or "y25" (validated schema)
    gravity: float
    link_moments: str
    normal_iterations: int
    curve_geometry: str = "every_body"               # or "contact_only" (DYTSI, MODEL.md §4, §6)
    contacts: list = field(default_factory=list)
    bodies: list = field(default_factory=list)
    wheelsets: list = field(default_factory=list)
    elements: list = field(default_factory=list)
    units: dict = field(default_factory=dict)        # dotted parameter → its SI unit ("-": none)
    sources: dict = field(default_factory=dict)      # dotted parameter → source
    base: Path = None                                 # folder for relative file names
    report_speeds: tuple = ()                         # speeds of the report's limit-cycle table [m/s]
    assessment_speeds: tuple = ()                     # speeds of the report's EN 14363 assessment [m/s]
    category: str = "freight"                         # Prud'homme's vehicle category (CATEGORIES)
    flexible_track: object = None                     # railhunt.track.flexible.FlexibleTrack; None: rigid track
    reference: str = ""                               # the published model it reproduces (REFERENCES)
    used: set = field(default_factory=set)

    def body(self, name):
        for b in self.wheelsets + self.bodies:
            if b.name == name:
                return b
        raise KeyError(name)


# --- expressions of parameters -------------------------------------------------------------------------
_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
        ast.Pow: operator.pow, ast.USub: operator.neg, ast.UAdd: operator.pos}


def _flatten(tree, prefix=""):
    out = {}
    for key, value in tree.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, dotted + "."))
        else:
            out[dotted] = value
    return out


class _Evaluator:
    def __init__(self, values: dict, where: str):
        self.values = values
        self.where = where
        self.used = set()

    def number(self, value, what: str) -> float:
        if isinstance(value, bool):
            raise RailhuntInputError(f"{self.where}: '{what}' must be a number, got {value!r}")
        if isinstance(value, (int, float)):
            out = float(value)
        elif isinstance(value, str):
            out = self._expression(value, what)
        else:
            raise RailhuntInputError(f"{self.where}: '{what}' must be a number or an expression, got {value!r}")
        if math.isnan(out):
            raise RailhuntInputError(f"{self.where}: '{what}' is not a number")
        return out

    def finite(self, value, what: str) -> float:
        out = self.number(value, what)
        if not math.isfinite(out):
            raise RailhuntInputError(f"{self.where}: '{what}' must be finite, got {out}")
        return out

    def _expression(self, text: str, what: str) -> float:
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except SyntaxError:
            raise RailhuntInputError(f"{self.where}: '{what}' = {text!r} is not an expression") from None
        return float(self._node(tree.body, text, what))

    def _name(self, node) -> str | None:
        if isinstance(node, ast.Name):
            return node.id
        if isinstance(node, ast.Attribute):
            head = self._name(node.value)
            return None if head is None else f"{head}.{node.attr}"
        return None

    def _node(self, node, text, what):
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return node.value
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](self._node(node.left, text, what), self._node(node.right, text, what))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](self._node(node.operand, text, what))
        name = self._name(node)
        if name == "inf":
            return math.inf
        if name is not None:
            if name not in self.values:
                raise RailhuntInputError(f"{self.where}: '{what}' uses the unknown parameter '{name}'")
            value = self.values[name]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise RailhuntInputError(f"{self.where}: '{what}' uses parameter '{name}' = {value!r}, "
                                         "which is not a number")
            self.used.add(name)
            return value
        raise RailhuntInputError(f"{self.where}: '{what}' = {text!r}: only numbers, parameters, + − × / ** allowed")

    def text(self, value, what: str) -> str:
        """A string option, or the string value of a parameter it names."""
        if not isinstance(value, str):
            raise RailhuntInputError(f"{self.where}: '{what}' must be a string, got {value!r}")
        if value in self.values and isinstance(self.values[value], str):
            self.used.add(value)
            return self.values[value]
        return value


# --- loading -----------------------------------------------------------------------------------------
def builtin_vehicles() -> list[str]:
    """Names of the vehicles shipped with railhunt."""
    folder = resources.files("railhunt.data").joinpath("vehicles")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def description_path(name_or_file) -> Path:
    """The file of a built-in vehicle name or a path."""
    text = str(name_or_file)
    folder = resources.files("railhunt.data").joinpath("vehicles")
    if text in builtin_vehicles():
        return Path(str(folder.joinpath(text + ".toml")))
    path = Path(text)
    if not path.is_file():
        raise RailhuntInputError(f"vehicle {text!r} is neither a file nor one of {', '.join(builtin_vehicles())}")
    return path


def load_description(vehicle="y25_empty", parameters: dict | None = None) -> VehicleDescription:
    """Read and validate a vehicle description.

    Parameters
    ----------
    vehicle : str or Path
        A built-in name (:func:`builtin_vehicles`) or a TOML file.
    parameters : dict, optional
        Nested parameter values that replace the file's (values only; e.g. from ``--set`` or
        a validated :class:`~railhunt.vehicle.parameters.WagonParameters`).
    """
    path = description_path(vehicle)
    data = read_toml(path)
    return build_description(data, str(path), base=path.parent, parameters=parameters)


def _check_keys(item: dict, allowed: set, where: str):
    if not isinstance(item, dict):
        raise RailhuntInputError(f"{where} must be a table")
    for key in item:
        if key not in allowed:
            raise RailhuntInputError(f"{where}: unknown key '{key}'")


def _parameter_values(tree: dict, kind: str, source: str):
    """Nested [parameters] → (nested values [SI], their SI units, sources): a described
    parameter's value is converted from its ``unit`` to coherent SI (:func:`railhunt.vehicle.units.to_si`)."""
    values, units, sources = {}, {}, {}

    def walk(node, out, prefix):
        for key, value in node.items():
            dotted = f"{prefix}{key}"
            if isinstance(value, dict) and "value" in value and kind == "described":
                extra = set(value) - {"value", "unit", "source"}
                if extra:
                    raise RailhuntInputError(f"{source}: parameter '{dotted}': unknown key '{sorted(extra)[0]}'")
                for need in ("unit", "source"):
                    if not isinstance(value.get(need), str):
                        raise RailhuntInputError(f"{source}: parameter '{dotted}' needs its {need}")
                v = value["value"]
                if isinstance(v, (int, float)) and not isinstance(v, bool) and not math.isfinite(v):
                    raise RailhuntInputError(f"{source}: parameter '{dotted}' must be finite")
                # the model computes in coherent SI: a value given in mm, t or kN/m is converted
                out[key], units[dotted] = to_si(v, value["unit"], f"{source}: parameter '{dotted}'")
                sources[dotted] = value["source"]
            elif isinstance(value, dict):
                out[key] = {}
                walk(value, out[key], dotted + ".")
            elif kind == "described":
                raise RailhuntInputError(f"{source}: parameter '{dotted}' must be {{value, unit, source}}")
            else:
                out[key] = value

    walk(tree, values, "")
    return values, units, sources


def _substitute(obj, subs: dict):
    if isinstance(obj, str):
        for key, value in subs.items():
            obj = obj.replace("{" + key + "}", str(value))
        return obj
    if isinstance(obj, list):
        return [_substitute(v, subs) for v in obj]
    if isinstance(obj, dict):
        return {k: _substitute(v, subs) for k, v in obj.items() if k != "each"}
    return obj


def _expand_each(items, where):
    out = []
    for k, item in enumerate(items):
        each = item.get("each") if isinstance(item, dict) else None
        if each is None:
            out.append((f"{where}[{k}]", item))
            continue
        if not isinstance(each, list) or not all(isinstance(e, dict) for e in each):
            raise RailhuntInputError(f"{where}[{k}]: 'each' must be a list of tables of substitutions")
        for j, subs in enumerate(each):
            out.append((f"{where}[{k}] (each {j + 1})", _substitute(item, subs)))
    return out


def _speed_list(veh: dict, key: str, source, ev) -> tuple:
    """``[vehicle] key``: a list of positive speeds [m/s] (empty when absent), each through the
    description's evaluator ``ev`` (a number or an expression of its parameters)."""
    speeds = veh.get(key, [])
    if not isinstance(speeds, list):
        raise RailhuntInputError(f"{source}: [vehicle] {key} must be a list of speeds [m/s]")
    out = tuple(ev.finite(v, f"{key}[{k}]") for k, v in enumerate(speeds))
    if any(v <= 0 for v in out):
        raise RailhuntInputError(f"{source}: [vehicle] {key} must be positive")
    return out


def build_description(data: dict, source: str, base: Path | None = None,
                      parameters: dict | None = None) -> VehicleDescription:
    """Validate the parsed TOML of a description (see :func:`load_description`)."""
    _check_keys(data, _TOP_KEYS, source)
    veh = data.get("vehicle")
    if veh is None:
        raise RailhuntInputError(f"{source}: missing [vehicle] table")
    _check_keys(veh, _VEHICLE_KEYS, f"{source}: [vehicle]")
    kind = veh.get("parameters", "described")
    if kind not in ("described", "y25"):
        raise RailhuntInputError(f"{source}: [vehicle] parameters must be 'described' or 'y25'")
    values, units, sources = _parameter_values(data.get("parameters", {}), kind, source)
    if kind == "y25":   # the Y25 schema's own parameter file, with the description's changes over it
        from railhunt.vehicle.parameters import load_parameters, to_dict
        values = _merge_values(to_dict(load_parameters()), values, source)
    if parameters is not None:
        values = _merge_values(values, parameters, source)
    if kind == "y25":
        from railhunt.vehicle.parameters import from_dict, unit_table
        from_dict(values, source)                        # validated against the Y25 schema
        units, sources = unit_table(), {}
    flat = _flatten(values)
    ev = _Evaluator(flat, source)
    desc = VehicleDescription(
        name=str(veh.get("name", Path(source).stem)), description=str(veh.get("description", "")),
        source=source, parameters=values, parameter_kind=kind,
        gravity=ev.finite(veh.get("gravity", 9.81), "vehicle.gravity"),
        link_moments=veh.get("link_moments", "track"), curve_geometry=veh.get("curve_geometry", "every_body"),
        normal_iterations=int(veh.get("normal_iterations", 2)), units=units, sources=sources, base=base)
    desc.report_speeds = _speed_list(veh, "report_speeds", source, ev)
    desc.assessment_speeds = _speed_list(veh, "assessment_speeds", source, ev)
    desc.category = str(veh.get("category", "freight"))
    desc.reference = str(veh.get("reference", ""))
    if desc.reference and desc.reference not in REFERENCES:
        raise RailhuntInputError(f"{source}: [vehicle] reference must be one of {', '.join(REFERENCES)}, "
                                 f"not {desc.reference!r}")
    if desc.category not in CATEGORIES:
        raise RailhuntInputError(f"{source}: [vehicle] category must be one of {', '.join(CATEGORIES)}, "
                                 f"not {desc.category!r}")
    if desc.link_moments not in ("track", "body_axes"):
        raise RailhuntInputError(f"{source}: [vehicle] link_moments must be 'track' or 'body_axes'")
    if "flexible_track" in data:         # rail masses on springs and dampers (docs/track.md)
        from railhunt.track.flexible import read_flexible_track
        ft = read_flexible_track(data["flexible_track"], f"{source}: [flexible_track]")
        desc.flexible_track = ft if ft.supports else None
    if desc.curve_geometry not in ("every_body", "contact_only"):
        raise RailhuntInputError(f"{source}: [vehicle] curve_geometry must be 'every_body' or 'contact_only'")
    for where, item in _expand_each(data.get("contact", []), f"{source}: [[contact]]"):
        ev.where = where
        ck = item.get("kind") if isinstance(item, dict) else None
        if ck not in _CONTACT_KEYS:
            raise RailhuntInputError(f"{where}: kind must be one of {', '.join(_CONTACT_KEYS)}")
        _check_keys(item, _CONTACT_KEYS[ck], where)
        vals = {}
        for key, value in item.items():
            if key in ("name", "kind", "source"):
                continue
            if key in ("wheel", "rail", "file"):
                vals[key] = ev.text(value, key)
            elif key == "tread_model":
                from railhunt.contact.conformal import TREAD_MODELS
                vals[key] = ev.text(value, key)
                if vals[key] not in TREAD_MODELS:
                    raise RailhuntInputError(f"{where}: tread_model must be one of {', '.join(TREAD_MODELS)}, "
                                             f"got {vals[key]!r}")
            elif key == "nominal_load" and value == "static":
                vals[key] = "static"
            else:
                vals[key] = ev.finite(value, key)
        desc.contacts.append(ContactSpec(name=_name(item, where), kind=ck, values=vals))
    names = set()
    for where, item in _expand_each(data.get("body", []), f"{source}: [[body]]"):
        ev.where = where
        _check_keys(item, _BODY_KEYS, where)
        spec = BodySpec(**_body_fields(item, ev, where))
        spec.follows = bool(item.get("follows", False))
        _add_name(names, spec.name, where)
        desc.bodies.append(spec)
    contacts = {c.name for c in desc.contacts}
    for where, item in _expand_each(data.get("wheelset", []), f"{source}: [[wheelset]]"):
        ev.where = where
        _check_keys(item, _WHEELSET_KEYS, where)
        spec = WheelsetSpec(**_body_fields(item, ev, where))
        known = ", ".join(sorted(contacts)) or "none: the file has no [[contact]]"
        if "contact" not in item:
            raise RailhuntInputError(f"{where}: wheelset {spec.name!r} has no contact: give 'contact', the name of a "
                                     f"[[contact]] ({known})")
        spec.contact = ev.text(item["contact"], "contact")
        if spec.contact not in contacts:
            raise RailhuntInputError(f"{where}: wheelset {spec.name!r}: contact {spec.contact!r} is not a [[contact]] "
                                     f"of this vehicle ({known})")
        spec.formulation = ev.text(item.get("formulation", "rigid"), "formulation")
        if spec.formulation not in FORMULATIONS:
            raise RailhuntInputError(f"{where}: formulation must be one of {', '.join(FORMULATIONS)}")
        for key in ("friction_coefficient", "normal_damping", "shear_modulus"):
            if key in item:      # an infinite friction coefficient is linear creep
                value = ev.number(item[key], key) if key == "friction_coefficient" else ev.finite(item[key], key)
                if value < 0.0:
                    raise RailhuntInputError(f"{where}: {key} must not be negative")
                setattr(spec, key, value)
        for key, choices in (("gyroscopic", ("axisymmetric", "body_euler")),
                             ("roll_moment_lever", ("full", "lateral_only")),
                             ("normal_damping_law", ("hunt_crossley", "kelvin_voigt"))):
            if key in item:
                value = ev.text(item[key], key)
                if value not in choices:
                    raise RailhuntInputError(f"{where}: {key} must be one of {', '.join(choices)}")
                setattr(spec, key, value)
        if "curve_yaw_lever" in item:
            spec.curve_yaw_lever = ev.finite(item["curve_yaw_lever"], "curve_yaw_lever")
        if "contact_half_distance" in item:
            spec.contact_half_distance = ev.finite(item["contact_half_distance"], "contact_half_distance")
            if not spec.contact_half_distance > 0.0:
                raise RailhuntInputError(f"{where}: contact_half_distance must be > 0 [m]")
        if "spin_moment" in item:
            if not isinstance(item["spin_moment"], bool):
                raise RailhuntInputError(f"{where}: spin_moment must be true or false")
            spec.spin_moment = item["spin_moment"]
        bad = [c for c in spec.coordinates if c not in ("x", "y", "pitch", "yaw")]
        if bad or "y" not in spec.coordinates or "yaw" not in spec.coordinates:
            raise RailhuntInputError(f"{where}: a wheelset's coordinates are y, yaw and optionally x and pitch "
                                     "(z and roll follow from its contact formulation)")
        _add_name(names, spec.name, where)
        desc.wheelsets.append(spec)
    if not desc.wheelsets:
        raise RailhuntInputError(f"{source}: a vehicle needs at least one [[wheelset]]")
    for where, item in _expand_each(data.get("element", []), f"{source}: [[element]]"):
        ev.where = where
        desc.elements.extend(_elements(item, ev, where, names))
    unused = sorted(set(flat) - ev.used - {"name"})
    if unused and kind == "described":
        raise RailhuntInputError(f"{source}: parameter '{unused[0]}' is not used by the vehicle")
    desc.used = ev.used
    return desc


def _merge_values(base: dict, changes: dict, source: str) -> dict:
    out = copy.deepcopy(base)

    def walk(dst, src, prefix):
        for key, value in src.items():
            dotted = f"{prefix}{key}"
            if key not in dst:
                raise RailhuntInputError(f"{source}: unknown parameter '{dotted}'")
            if isinstance(value, float) and math.isnan(value):
                # a change comes from --set or parameters={...}: name it as the user wrote it
                raise RailhuntInputError(f"{source}: parameter '{dotted}' is set to nan (--set {dotted}=nan); "
                                         "give a number")
            if isinstance(value, dict):
                if not isinstance(dst[key], dict):
                    raise RailhuntInputError(f"{source}: parameter '{dotted}' is a value, not a table")
                walk(dst[key], value, dotted + ".")
            else:
                dst[key] = value

    walk(out, changes, "")
    return out


def _name(item, where):
    name = item.get("name")
    if not isinstance(name, str) or not name:
        raise RailhuntInputError(f"{where}: missing name")
    return name


def _add_name(names, name, where):
    if name in names or name == "track":
        raise RailhuntInputError(f"{where}: the name {name!r} is used twice")
    names.add(name)


def _vector(value, ev, what, n=3):
    if not isinstance(value, list) or len(value) != n:
        raise RailhuntInputError(f"{ev.where}: '{what}' must be a list of {n} values")
    return tuple(ev.finite(v, f"{what}[{k}]") for k, v in enumerate(value))


def _body_fields(item, ev, where):
    for need in ("mass", "inertia", "position", "coordinates"):
        if need not in item:
            raise RailhuntInputError(f"{where}: missing '{need}'")
    mass = ev.finite(item["mass"], "mass")
    if mass <= 0.0:
        raise RailhuntInputError(f"{where}: mass must be positive, got {mass:g} kg")
    inertia = _vector(item["inertia"], ev, "inertia")
    if min(inertia) < 0.0:
        raise RailhuntInputError(f"{where}: inertia must not be negative")
    coords = item["coordinates"]
    if not isinstance(coords, list) or any(c not in COORDINATES for c in coords) or len(set(coords)) != len(coords):
        raise RailhuntInputError(f"{where}: coordinates must be distinct names from {', '.join(COORDINATES)}")
    return dict(name=_name(item, where), mass=mass, inertia=inertia, position=_vector(item["position"], ev, "position"),
                coordinates=tuple(coords), source=str(item.get("source", "")))


def _elements(item, ev, where, names) -> list[ElementSpec]:
    """One [[element]] entry → its elements (mirrored pair, one per direction)."""
    kind = item.get("kind") if isinstance(item, dict) else None
    if kind not in ELEMENT_KINDS:
        raise RailhuntInputError(f"{where}: kind must be one of {', '.join(ELEMENT_KINDS)}")
    law = ELEMENT_KINDS[kind]
    _check_keys(item, _ELEMENT_COMMON | set(law), where)
    name = _name(item, where)
    bodies = item.get("bodies")
    n_bodies = 1 if kind == "pendulum" else 2
    if not isinstance(bodies, list) or len(bodies) != n_bodies:
        raise RailhuntInputError(f"{where}: 'bodies' must name {n_bodies} bodies")
    for b in bodies:
        if b not in names and b != "track":
            raise RailhuntInputError(f"{where}: element {name!r} is on body {b!r}, which does not exist")
    if kind in ("centre_pivot", "pendulum") and "track" in bodies:
        raise RailhuntInputError(f"{where}: a {kind} joins two bodies")
    if kind == "pendulum":
        points = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    elif "at" in item:
        p = _vector(item["at"], ev, "at")
        points = (p, p)
    elif "points" in item:
        pts = item["points"]
        if not isinstance(pts, list) or len(pts) != 2:
            raise RailhuntInputError(f"{where}: 'points' must hold the two ends")
        points = (_vector(pts[0], ev, "points[0]"), _vector(pts[1], ev, "points[1]"))
    else:
        raise RailhuntInputError(f"{where}: give the element's point ('at') or its two ends ('points')")
    if kind in ("centre_pivot", "side_bearer", "pendulum", "vector_damper"):
        dirs = ["z"] if kind != "centre_pivot" else ["roll", "pitch", "yaw"]
    elif "directions" in item:
        dirs = item["directions"]
    elif "direction" in item:
        dirs = [item["direction"]]
    else:
        raise RailhuntInputError(f"{where}: missing 'direction'")
    if kind not in ("centre_pivot",) and any(d not in AXES for d in dirs):
        raise RailhuntInputError(f"{where}: directions must be x, y or z")
    out = []
    sides = SIDES if item.get("mirror", False) else (None,)
    for side in sides:
        sgn = -1.0 if side == "right" else 1.0
        pts = tuple((p[0], sgn * p[1], p[2]) for p in points)
        for k, d in enumerate(dirs):
            nm = name.replace("{side}", side) if side else name
            if len(dirs) > 1 and "{direction}" not in nm:
                nm = f"{nm}_{d}"
            nm = nm.replace("{direction}", d)
            here = f"{where}: {kind} element {nm!r}"      # the expanded name, as the outputs call it
            ev.where = here
            params = {}
            for key, default in law.items():
                value = item.get(key, default)
                if value is None:
                    raise RailhuntInputError(f"{here} needs '{key}'")
                if isinstance(value, list):
                    if len(value) != len(dirs):
                        raise RailhuntInputError(f"{here}: '{key}' needs one value per direction")
                    value = value[k]
                params[key] = ev.number(value, key)
                if not math.isfinite(params[key]) and not key.startswith(("clearance_", "low", "high")):
                    raise RailhuntInputError(f"{here}: '{key}' must be finite")
                if key in NON_NEGATIVE and params[key] < 0.0:
                    raise RailhuntInputError(f"{here}: '{key}' must not be negative, got {params[key]:g}")
            ev.where = where
            out.append(ElementSpec(name=nm, kind=kind, bodies=tuple(bodies), points=pts, direction=d,
                                   params=params, source=str(item.get("source", ""))))
    return out
