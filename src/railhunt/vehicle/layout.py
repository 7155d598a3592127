"""Where everything lives in the wagon's state vector, with names and units.

State vector (84 entries) = 25 coordinates q, their 25 rates, and 34 friction states K:

* wheelsets 1–4 (leading first), 4 coordinates each: ``x`` longitudinal [m] (relative to the
  nominal position in the frame moving with the vehicle), ``y`` lateral [m], ``pitch`` [rad]
  (the perturbation of the spin angle about the axle), ``yaw`` [rad];
* bogie frames 1–2 (front first; the seed's bodies 5 and 6): ``y`` [m], ``z`` [m], ``roll``
  [rad], ``yaw`` [rad];
* carbody (the seed's body 7): ``roll`` [rad];
* friction states K of the Kolsch elements: 24 primary (wheelset, side, direction) [N], 6 pivot
  (bogie, axis) [N m], 4 side bearers (bogie, side) [N].

Axes: x forward, y lateral towards the LEFT rail, z up; roll, pitch and yaw are right-handed
rotations about x, y, z. Each wheelset's vertical position and roll follow from its lateral
displacement through the contact table (seed §3).
"""
from __future__ import annotations

import numba

N_WHEELSETS = 4
N_BOGIES = 2
N_DOF = 25
N_MECH = 2 * N_DOF

WS_COORDS = (("x", "m", "longitudinal displacement"), ("y", "m", "lateral displacement"),
             ("pitch", "rad", "spin perturbation about the axle"), ("yaw", "rad", "yaw angle"))
BOGIE_COORDS = (("y", "m", "lateral displacement"), ("z", "m", "vertical displacement"),
                ("roll", "rad", "roll angle"), ("yaw", "rad", "yaw angle"))
#: The wagon's bodies, as results and figures name them: wheelsets leading first, bogie frames front first.
BODIES = ("wheelset1", "wheelset2", "wheelset3", "wheelset4", "bogie1", "bogie2", "carbody")
SIDES = ("left", "right")
DIRECTIONS = ("x", "y", "z")
PIVOT_AXES = ("roll", "pitch", "yaw")


@numba.njit(cache=True)
def ws(i: int, coord: int) -> int:
    """Index in q of coordinate ``coord`` (0 x, 1 y, 2 pitch, 3 yaw) of wheelset ``i`` (0..3)."""
    return 4 * i + coord


@numba.njit(cache=True)
def bogie(b: int, coord: int) -> int:
    """Index in q of coordinate ``coord`` (0 y, 1 z, 2 roll, 3 yaw) of bogie ``b`` (0, 1)."""
    return 16 + 4 * b + coord


CARBODY_ROLL = 24

K_PRIMARY = N_MECH                      # 24 states: ((wheelset*2 + side)*3 + direction)
K_PIVOT = K_PRIMARY + 24                # 6 states: bogie*3 + axis
K_BEARER = K_PIVOT + 6                  # 4 states: bogie*2 + side
N_STATE = K_BEARER + 4                  # rigid contact (seed §3)

# elastic contact (docs/equations.md §W7): the wheelsets' vertical position and roll are free
# coordinates, appended after the friction states so that every index above stays the same
E_Q = N_STATE                           # 8 states: wheelset*2 + (0 z, 1 roll)
E_QD = E_Q + 8                          # their rates
N_STATE_ELASTIC = E_QD + 8
ELASTIC_COORDS = (("z", "m", "vertical displacement"), ("roll", "rad", "roll angle"))


@numba.njit(cache=True)
def k_primary(i: int, side: int, direction: int) -> int:
    return K_PRIMARY + (2 * i + side) * 3 + direction


@numba.njit(cache=True)
def k_pivot(b: int, axis: int) -> int:
    return K_PIVOT + 3 * b + axis


@numba.njit(cache=True)
def k_bearer(b: int, side: int) -> int:
    return K_BEARER + 2 * b + side


def dof_table() -> list[tuple[str, str, str]]:
    """(name, unit, description) of the 25 degrees of freedom, in state order."""
    rows = []
    for i in range(N_WHEELSETS):
        for name, unit, doc in WS_COORDS:
            rows.append((f"wheelset{i + 1}_{name}", unit, f"wheelset {i + 1} {doc}"))
    for b in range(N_BOGIES):
        for name, unit, doc in BOGIE_COORDS:
            rows.append((f"bogie{b + 1}_{name}", unit, f"bogie frame {b + 1} {doc}"))
    rows.append(("carbody_roll", "rad", "carbody roll angle about the line through the pivots"))
    return rows


def body_of_state(name: str) -> str:
    """The body a state name belongs to (``wheelset2_y`` → ``wheelset2``)."""
    for b in BODIES:
        if name.startswith(b):
            return b
    return name.split("_")[0]


#: Endings of the coordinates that can name a mode's body (:func:`mode_coordinate`).
MODE_COORDINATES = ("_y", "_yaw", "_roll", "_z", "_x")
#: Endings of the coordinates of a hunting mode: lateral displacement and yaw (the kinematic
#: oscillation of a wheelset and the bogie or body it steers). A mode whose largest coordinate is
#: another (a wheelset bouncing on its contact springs, a frame pitching) is not hunting.
HUNTING_COORDINATES = ("_y", "_yaw")


def mode_coordinate(mode, state_names, state_kinds=None) -> str | None:
    """The coordinate that moves most in a mode: the state of largest |component| among the lateral,
    vertical, longitudinal, roll and yaw coordinates [m or rad, compared as they are]; rates and
    dry-friction states are not coordinates, so they never name it.

    With ``state_kinds`` (0 a coordinate, 1 a rate, 2 a first-order state: any assembled vehicle's
    ``VehicleModel.state_kinds()``) the coordinates are the states of kind 0; without, the wagon's
    layout (its first :data:`N_DOF` states). None where the mode has no such coordinate.
    """
    import numpy as np

    mode = np.asarray(mode)
    names = list(state_names)
    if state_kinds is None:
        idx = range(min(N_DOF, len(names)))
    else:
        idx = [k for k, kind in enumerate(state_kinds) if kind == 0 and k < len(names)]
    best, size = None, -1.0
    for k in idx:
        if names[k].endswith(MODE_COORDINATES) and float(abs(mode[k])) > size:
            best, size = names[k], float(abs(mode[k]))
    return best


def mode_body(mode, state_names, state_kinds=None) -> str | None:
    """The body whose coordinates move most in a mode: the body of :func:`mode_coordinate`
    (``<body>_<coordinate>``; without ``state_kinds``, the wagon's layout names it)."""
    name = mode_coordinate(mode, state_names, state_kinds)
    if name is None:
        return None
    return body_of_state(name) if state_kinds is None else name.rsplit("_", 1)[0]


def is_hunting_mode(mode, state_names, state_kinds=None) -> bool:
    """Whether a mode's largest coordinate (:func:`mode_coordinate`) is a lateral displacement or a
    yaw (:data:`HUNTING_COORDINATES`)."""
    name = mode_coordinate(mode, state_names, state_kinds)
    return name is not None and name.endswith(HUNTING_COORDINATES)


def n_state(formulation: str = "rigid") -> int:
    """Length of the state vector for a contact formulation ("rigid" or "elastic")."""
    return N_STATE_ELASTIC if formulation == "elastic" else N_STATE


def state_kinds(formulation: str = "rigid"):
    """Kind of every state, in state order: 0 a coordinate, 1 a rate, 2 a friction state."""
    import numpy as np

    kinds = np.full(n_state(formulation), 2, dtype=int)
    kinds[:N_DOF] = 0
    kinds[N_DOF:N_MECH] = 1
    if formulation == "elastic":
        kinds[E_Q:E_QD] = 0
        kinds[E_QD:] = 1
    return kinds


def state_table(formulation: str = "rigid") -> list[tuple[str, str, str]]:
    """(name, unit, description) of all states (84 rigid, 100 elastic), in state order."""
    dofs = dof_table()
    rows = list(dofs)
    for name, unit, doc in dofs:
        rate_unit = {"m": "m/s", "rad": "rad/s"}[unit]
        rows.append((f"{name}_rate", rate_unit, f"rate of {doc}"))
    for i in range(N_WHEELSETS):
        for s, side in enumerate(SIDES):
            for d in DIRECTIONS:
                rows.append((f"K_primary_ws{i + 1}_{side}_{d}", "N",
                             f"Kolsch friction state, primary suspension, wheelset {i + 1} {side} axle box, {d}"))
    for b in range(N_BOGIES):
        for axis in PIVOT_AXES:
            rows.append((f"K_pivot_bogie{b + 1}_{axis}", "N m", f"Kolsch friction moment, centre pivot {b + 1}, {axis}"))
    for b in range(N_BOGIES):
        for side in SIDES:
            rows.append((f"K_bearer_bogie{b + 1}_{side}", "N",
                         f"Kolsch friction force, side bearer of bogie {b + 1}, {side}, longitudinal"))
    if formulation == "elastic":
        coords = [(f"wheelset{i + 1}_{name}", unit, f"wheelset {i + 1} {doc}")
                  for i in range(N_WHEELSETS) for name, unit, doc in ELASTIC_COORDS]
        rows += coords
        rows += [(f"{name}_rate", {"m": "m/s", "rad": "rad/s"}[unit], f"rate of {doc}") for name, unit, doc in coords]
    assert len(rows) == n_state(formulation)
    return rows


# --- auxiliary outputs the kernel writes on every evaluation (aux array) -------------------------
# per wheel (wheelset i, side s), AUX_WHEEL + (2*i + s)*AUX_PER_WHEEL + k:
WHEEL_AUX = ("normal_force", "creep_force_x", "creep_force_y", "spin_moment",
             "creepage_x", "creepage_y", "creepage_spin", "vertical_force", "lateral_force",
             "normal_yaw_moment")
WHEEL_AUX_UNITS = ("N", "N", "N", "N m", "1", "1", "1/m", "N", "N", "N m")
# vertical_force (Q) and lateral_force (Y) are the total contact force on the wheel in the track
# frame (normal + creep), Y positive towards the left rail. normal_yaw_moment is the yaw moment of
# the normal force about the wheelset centre (the gravitational yaw stiffness of a yawed wheelset).
AUX_PER_WHEEL = len(WHEEL_AUX)
AUX_WHEEL = 0
# per primary element (wheelset i, side s, direction d): displacement and force
AUX_PRIMARY = AUX_WHEEL + 8 * AUX_PER_WHEEL
PRIMARY_AUX = ("displacement", "force")
PRIMARY_AUX_UNITS = ("m", "N")
AUX_PIVOT_LOAD = AUX_PRIMARY + 24 * 2     # 2 vertical pivot loads [N]
AUX_BEARER_LOAD = AUX_PIVOT_LOAD + 2      # 4 side-bearer loads [N]
AUX_MIN_NORMAL = AUX_BEARER_LOAD + 4      # smallest wheel normal force [N]
AUX_SPEED = AUX_MIN_NORMAL + 1            # vehicle speed [m/s]
N_AUX = AUX_SPEED + 1
