"""A scalar parameter of a vehicle as the parameter of a continuation (issue 10: "continuation in any
scalar parameter of the vehicle description (e.g. K_clear, a friction coefficient), with the same
code" as in the speed).

The shooting problem's ``args_of(p)`` gives the compiled kernel its arguments for a parameter value.
For the speed that is one number in them; for a parameter of the description (a stiffness, a
friction coefficient, the impact stiffness K_clear) the assembled arrays change. Assembling the
vehicle again for every value costs 0.32 s on the Y25 wagon and 30 ms on the Cooperrider car
(measured), ten times one period's run of the wagon, and a chord iteration changes the value at
every run. Most parameters enter the assembled arrays linearly (element stiffnesses, damping,
friction coefficients): then the arrays are interpolated between two assemblies, exactly. Whether
they do is tested, not assumed: a third assembly, at the middle of the range, must equal the mean of
the two ends to rounding in every array, and the arrays are assembled again for every value
(:data:`MODELS_KEPT` kept) where it does not (e.g. a mass, through the inverse mass matrix).
"""
from __future__ import annotations

import copy
import math
from collections import OrderedDict
from typing import Callable

import numpy as np

from railhunt.errors import RailhuntInputError

#: The parameter's unit in the arclength, as a fraction of its start value: 0.25 %, as the speed's
#: unit (:data:`~railhunt.studies.vehicle_continuation.SPEED_SCALE`, 0.05 m/s) is of 20 m/s.
PARAMETER_SCALE_FRACTION = 2.5e-3
#: Relative tolerance of the affinity test of the assembled arrays (rounding of a few operations).
AFFINE_RTOL = 1e-12
#: Assemblies kept for parameters that do not enter the arrays linearly.
MODELS_KEPT = 8
#: Positions in ``VehicleModel.args`` of the speed profile and of the per-model scratch arrays (aux,
#: work, ref), which are not the model's data; position 1 is the contact tables.
_SPEED_ARGS = (2, 3)
_SCRATCH_ARGS = (6, 7, 8)
_TABLE_ARG = 1


class ModelParameter:
    """A scalar parameter ``key`` of a vehicle at a fixed speed, as a continuation parameter.

    Parameters
    ----------
    key : str
        The parameter's name (a dotted key of the Y25's parameter file, or a name of a
        description's ``[parameters]``).
    unit : str
        Its unit.
    value, to_value : float
        The start value and the value the branch is followed towards [unit].
    speed : float
        The fixed speed [m/s].
    build : callable
        ``build(q) -> VehicleModel``: the vehicle assembled with the parameter at q.
    log : bool
        Continue in log10 of the parameter (for one spanning decades, e.g. K_clear from 1e7 to
        1e9 N/m, seed §4.4): the continuation coordinate is then p = log10(q), named
        ``log10(key)``; ``value`` and ``to_value`` stay in the parameter's unit.

    Attributes
    ----------
    name, name_unit : str
        The continuation coordinate's name and unit (``key`` and ``unit``, or their log10).
    start, target : float
        ``value`` and ``to_value`` in the continuation coordinate.
    scale : float
        The coordinate's unit in the arclength: :data:`PARAMETER_SCALE_FRACTION` of the start
        value, or the same relative change in log10.

    Raises
    ------
    RailhuntInputError
        If the range is empty, or the parameter changes the contact tables or the size of the
        model (its states or elements): a continuation cannot re-compute tables at every run.
    """

    def __init__(self, key: str, unit: str, value: float, to_value: float, speed: float,
                 build: Callable[[float], object], log: bool = False):
        value, to_value, speed = float(value), float(to_value), float(speed)
        for name, v in (("start value", value), ("target value", to_value)):
            if not math.isfinite(v):
                raise RailhuntInputError(f"the {name} of {key} must be a finite number, got {v!r}")
        if to_value == value:
            raise RailhuntInputError(f"the target value of {key} equals its start value {value:g}: nothing to follow")
        if not (math.isfinite(speed) and speed > 0):
            raise RailhuntInputError(f"the speed must be a positive number [m/s], got {speed!r}")
        if log and not (value > 0 and to_value > 0):
            raise RailhuntInputError(f"a logarithmic continuation needs positive values of {key}, "
                                     f"got {value:g} → {to_value:g}")
        self.key, self.unit, self.value, self.to_value, self.speed = key, unit, value, to_value, speed
        self.build, self.log = build, bool(log)
        if self.log:
            self.name = f"log10({key})"
            self.name_unit = "log10" if unit in ("", "-") else f"log10({unit})"
            self.start, self.target = math.log10(value), math.log10(to_value)
            self.scale = PARAMETER_SCALE_FRACTION / math.log(10.0)
        else:
            self.name, self.name_unit, self.start, self.target = key, unit, value, to_value
            self.scale = PARAMETER_SCALE_FRACTION * (abs(value) if value != 0.0 else abs(to_value - value))
        a0 = self._model_args(build(value))
        a1 = self._model_args(build(to_value))
        am = self._model_args(build(0.5 * (value + to_value)))
        self._check_same_structure(a0, a1)
        self.affine = all(_affine(x, y, z) for i, (x, y, z) in enumerate(zip(a0, am, a1)) if _is_data(i))
        self._a0 = a0
        self._delta = [_difference(x, y) if _is_data(i) else None for i, (x, y) in enumerate(zip(a0, a1))]
        self._models = OrderedDict()

    def _model_args(self, model):
        return model.args([0.0], [self.speed])

    def _check_same_structure(self, a0, a1):
        if not np.array_equal(a0[_TABLE_ARG], a1[_TABLE_ARG]):
            raise RailhuntInputError(f"{self.key} changes the contact tables (they would be computed again for every "
                                     "value); continue in a parameter of the suspension, the bodies or the creep "
                                     "law instead")
        for i, (x, y) in enumerate(zip(a0, a1)):
            if _is_data(i) and (np.shape(x) != np.shape(y) or np.asarray(x).dtype != np.asarray(y).dtype
                                or (np.asarray(x).dtype.kind in "iub" and not np.array_equal(x, y))):
                raise RailhuntInputError(f"{self.key} changes the structure of the assembled model (its states, "
                                         "elements or switches), not only values; it cannot be a continuation parameter")

    def args(self, p: float) -> tuple:
        """The kernel's ``args`` at the continuation coordinate ``p`` (the parameter [unit], or its
        log10), at the fixed speed."""
        q = 10.0 ** float(p) if self.log else float(p)
        if not self.affine:
            return self._model_args(self._model_at(q))
        t = (q - self.value) / (self.to_value - self.value)
        return tuple(a if d is None else a + t * d for a, d in zip(self._a0, self._delta))

    def _model_at(self, q: float):
        m = self._models.pop(q, None)
        if m is None:
            m = self.build(q)
        self._models[q] = m
        while len(self._models) > MODELS_KEPT:
            self._models.popitem(last=False)
        return m

def shooting_axis(model, parameter, speed_scale: float):
    """The parameter of a vehicle's shooting problem: (args_of, scale, name, unit) of the speed
    (``parameter`` None; its arclength unit ``speed_scale`` [m/s]) or of a :class:`ModelParameter`."""
    if parameter is not None:
        return parameter.args, parameter.scale, parameter.name, parameter.name_unit

    def args_of(v):
        return model.args([0.0], [float(v)])

    return args_of, speed_scale, "speed", "m/s"


def _is_data(i: int) -> bool:
    return i not in _SPEED_ARGS and i not in _SCRATCH_ARGS


def _same(a, b) -> np.ndarray:
    """Entries equal in a and b (infinite ones, e.g. an unbounded friction coefficient, included)."""
    same = a == b
    if a.dtype.kind == "f":
        same |= np.isnan(a) & np.isnan(b)
    return same


def _affine(a0, am, a1) -> bool:
    a0, am, a1 = (np.asarray(a) for a in (a0, am, a1))
    if a0.dtype.kind != "f":
        return np.array_equal(a0, am) and np.array_equal(a0, a1)
    fixed = _same(a0, a1)
    if not np.all(_same(a0, am)[fixed]):
        return False
    v0, vm, v1 = a0[~fixed], am[~fixed], a1[~fixed]
    if not (np.all(np.isfinite(v0)) and np.all(np.isfinite(v1))):
        return False
    return bool(np.all(np.abs(vm - 0.5 * (v0 + v1)) <= AFFINE_RTOL * np.maximum(np.abs(v0), np.abs(v1))))


def _difference(a0, a1):
    """a1 − a0 where they differ, 0 where they are the same; None if they are equal throughout."""
    a0, a1 = np.asarray(a0), np.asarray(a1)
    same = _same(a0, a1)
    if np.all(same):
        return None
    return np.where(same, 0.0, a1 - np.where(same, 0.0, a0))


def vehicle_parameter(model, key: str, to_value: float, speed: float, log: bool = False) -> ModelParameter:
    """A parameter of a vehicle description (a name of its ``[parameters]``, dotted for nested
    tables; for the Y25 a dotted key of its parameter file, e.g. ``primary.impact_stiffness``) of
    ``model`` (a :class:`~railhunt.vehicle.model.VehicleModel`) as a continuation parameter
    (``log``: in log10, :class:`ModelParameter`).

    The vehicle is assembled again with the value changed, with the model's creep and friction
    switches: a model on the Y25's parameter schema (a :class:`~railhunt.vehicle.wagon.WagonModel`)
    from its parameters with the key replaced (so that the schema's checks apply) and its contact
    formulation and normal iterations, any other from its description's file.
    """
    desc = model.description
    params = getattr(model, "params", None)         # the Y25's parameter schema
    node = desc.parameters
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            where = ("its parameter file: railhunt params lists the keys" if params is not None
                     else "its [parameters] table")
            raise RailhuntInputError(f"unknown parameter '{key}' of {desc.name} ({where})")
        node = node[part]
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise RailhuntInputError(f"'{key}' is not a number ({node!r}): it cannot be a continuation parameter")
    if params is not None:
        from railhunt.vehicle.wagon import WagonModel

        def build(q):
            return WagonModel(params.replace(_source=f"continuation in {key}", **{key: float(q)}), creep=model.creep,
                              friction=model.friction, formulation=model.formulation,
                              normal_iterations=model.normal_iterations, vehicle=desc.source)
    else:
        from railhunt.vehicle.description import load_description
        from railhunt.vehicle.model import VehicleModel

        base = copy.deepcopy(desc.parameters)

        def build(q):
            values = copy.deepcopy(base)
            d = values
            parts = key.split(".")
            for part in parts[:-1]:
                d = d[part]
            d[parts[-1]] = float(q)
            return VehicleModel(load_description(desc.source, parameters=values), creep=model.creep,
                                friction=model.friction)

    return ModelParameter(key, desc.units.get(key) or "-", float(node), to_value, speed, build, log=log)
