"""The assembler: a :class:`~railhunt.vehicle.description.VehicleDescription` → the arrays of the
one compiled right-hand side (:mod:`railhunt.vehicle.kernel`), with the names and units
of every state and output.

State vector, in this order (docs/vehicles.md):

1. the coordinates: each wheelset's (x, y, pitch, yaw as it lists them), then each other body's
   free coordinates;
2. their rates, in the same order;
3. first-order states: the spin rate of a wheelset without a pitch coordinate, the internal
   displacement of a series spring–damper, the friction state K of every Kolsch element, centre
   pivot axis and side bearer, in the order of the elements;
4. the vertical position and roll of every wheelset whose contact leaves them free (elastic,
   table_reference), then their rates;
5. on a flexible track (``[flexible_track]``, docs/equations.md §T7), the displacement of each
   rail mass under each wheel (``{wheelset}_rail_{left|right}_{y|z}``), then their rates.

Auxiliary outputs: per wheel (layout.WHEEL_AUX), per recorded element its displacement and
force, the vertical joint loads, the side-bearer loads, the smallest wheel load, the speed, then
on a flexible track the force of each wheel on its rail.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from railhunt.errors import RailhuntInputError
from railhunt.track.table import RAIL_CHANNELS
from railhunt.vehicle import kernel as G
from railhunt.vehicle import wheel_contact as W
from railhunt.vehicle.layout import WHEEL_AUX, WHEEL_AUX_UNITS
from railhunt.vehicle.description import COORDINATES, VehicleDescription
from railhunt.vehicle.tables import contact_kernel_table

_COORD_UNIT = {"x": "m", "y": "m", "z": "m", "roll": "rad", "pitch": "rad", "yaw": "rad"}
_COORD_DOC = {"x": "longitudinal displacement", "y": "lateral displacement", "z": "vertical displacement",
              "roll": "roll angle", "pitch": "pitch angle", "yaw": "yaw angle"}
_RATE_UNIT = {"m": "m/s", "rad": "rad/s"}
_KIND_CODE = {"spring": G.LINEAR, "damper": G.LINEAR, "spring_damper": G.LINEAR, "vector_damper": G.VECTOR_DAMPER,
              "series_spring_damper": G.SERIES, "kolsch": G.KOLSCH, "clearance": G.CLEARANCE,
              "side_bearer": G.SIDE_BEARER, "centre_pivot": G.PIVOT_FRICTION, "pendulum": G.PENDULUM}
_RECORDED = {"spring", "damper", "spring_damper", "vector_damper", "series_spring_damper", "kolsch", "clearance"}


@dataclass
class Assembly:
    """The arrays of one vehicle (see :mod:`railhunt.vehicle.kernel`) and their names."""

    description: VehicleDescription
    g: np.ndarray
    tab: np.ndarray
    tmat: np.ndarray
    minv: np.ndarray
    mass_matrix: np.ndarray
    bb: np.ndarray
    blk: np.ndarray
    iw: np.ndarray
    rw: np.ndarray
    ie: np.ndarray
    re: np.ndarray
    jr: np.ndarray
    ji: np.ndarray
    qpairs: np.ndarray
    tsp: np.ndarray                    # sparse T: (body, component, coordinate) of each entry
    tsv: np.ndarray                    # ... and its value
    bpos: np.ndarray                   # (n_ws + n_bb, 2): x and height [m] of each body's centre of mass
    bref: np.ndarray                   # (n_block, 2): body (unified index) and component of each block coordinate
    states: list                       # (name, unit, description)
    kinds: np.ndarray                  # 0 coordinate, 1 rate, 2 first-order state
    aux_names: list                    # (name, unit)
    tables: dict = field(default_factory=dict)     # (contact, formulation) → ContactTable (None: not rolled)

    @property
    def n_state(self) -> int:
        return len(self.states)


def _nominal_half_distance(arr, formulation, y0, dy):
    """Lateral distance [m] of a wheel's contact point from the wheelset centre at y = 0 (the cross
    level's lever, eqs. §T4): the table's lever column, or the one-wheel spline's at η = 0."""
    if formulation == "table_reference":
        i, t = W.spline_interval.py_func(0.0, arr, y0, dy, arr.shape[0])
        return abs(float(W._spline.py_func(arr, i, t, W.R_LEVER)))
    y = y0 + dy * np.arange(arr.shape[0])
    return abs(float(np.interp(0.0, y, arr[:, W.T_SIDE + W.T_LEVER])))


def block_inverse(M: np.ndarray) -> np.ndarray:
    """Inverse of M with exact zeros between its uncoupled blocks (keeps symmetric states exact)."""
    n = M.shape[0]
    coupled = (M != 0.0)
    label = -np.ones(n, dtype=int)
    for start in range(n):
        if label[start] >= 0:
            continue
        stack = [start]
        label[start] = start
        while stack:
            k = stack.pop()
            for j in np.nonzero(coupled[k])[0]:
                if label[j] < 0:
                    label[j] = start
                    stack.append(j)
    inv = np.zeros_like(M)
    for lab in np.unique(label):
        idx = np.nonzero(label == lab)[0]
        inv[np.ix_(idx, idx)] = np.linalg.inv(M[np.ix_(idx, idx)])
    return inv



def _kernel_tables(desc: VehicleDescription, cache: bool):
    """Every (contact, formulation) pair the wheelsets use → (ContactTable or None, array, y0, dy, ylim)."""
    out = {}
    total = sum(b.mass for b in desc.wheelsets + desc.bodies)
    for ws in desc.wheelsets:
        key = (ws.contact, ws.formulation)
        if key in out:
            continue
        spec = next(c for c in desc.contacts if c.name == ws.contact)
        try:
            out[key] = contact_kernel_table(spec, ws.formulation, desc,
                                            total * desc.gravity / (2 * len(desc.wheelsets)), cache=cache)
        except RailhuntInputError as exc:
            raise RailhuntInputError(_contact_error(desc, spec, str(exc))) from None
    return out


#: Keys of a contact whose values place the wheels on their rails [m] (named in its errors).
_GEOMETRY_KEYS = ("wheel_radius", "gauge", "tape_circle_distance", "half_gauge", "y_max", "dy")


def _contact_error(desc: VehicleDescription, spec, message: str) -> str:
    """``message`` of a contact table that cannot be built, with the description file, the contact,
    the wheelsets on it and its geometry (a wheel radius or gauge in mm written as m fails here,
    in the profiles' geometry, far from the parameter). A message that names the file already is
    kept as it is."""
    if message.startswith(str(desc.source)):
        return message
    users = ", ".join(w.name for w in desc.wheelsets if w.contact == spec.name)
    geometry = ", ".join(f"{k} = {spec.values[k]:g} m" for k in _GEOMETRY_KEYS
                         if isinstance(spec.values.get(k), (int, float)))
    return (f"{desc.source}: contact {spec.name!r} (wheelsets {users}): {message}"
            + (f"; its geometry: {geometry} (check these values and their units)" if geometry else ""))


def _block_maps(desc: VehicleDescription):
    """Block coordinates, each body's T (6 × n_blk), and the joint constraints of followers."""
    coords = []                       # (body index in desc.bodies, coordinate)
    for b, body in enumerate(desc.bodies):
        for c in body.coordinates:
            coords.append((b, c))
    n_blk = len(coords)
    n_bb = len(desc.bodies)
    T = np.zeros((n_bb, 6, n_blk))
    for k, (b, c) in enumerate(coords):
        T[b, COORDINATES.index(c), k] = 1.0
    bodies = {body.name: b for b, body in enumerate(desc.bodies)}
    pivots = [e for e in desc.elements if e.kind == "centre_pivot" and e.direction == "roll"]
    joints = []
    for body_ix, body in enumerate(desc.bodies):
        if not body.follows:
            continue
        mine = [e for e in pivots if e.bodies[0] == body.name]
        if not mine:
            raise RailhuntInputError(f"{desc.source}: body {body.name!r} follows its joints but has no centre_pivot")
        # constraints: the follower's pivot point moves with the carrier's in y and z
        rows_f, rows_c = [], []
        for e in mine:
            if e.bodies[1] not in bodies:
                raise RailhuntInputError(f"{desc.source}: centre pivot {e.name!r} must join two bodies of the block")
            carrier = bodies[e.bodies[1]]
            rf = np.subtract(e.points[0], body.position)
            rc = np.subtract(e.points[1], desc.bodies[carrier].position)
            for ax in (1, 2):
                rows_f.append(_point_row(rf, ax))
                rows_c.append(_point_row(rc, ax) @ T[carrier])
            joints.append((e, body_ix, rf))
        A = np.array(rows_f)                          # (n_c, 6) on the follower's displacements
        C = np.array(rows_c)                          # (n_c, n_blk) on the carriers' coordinates
        free = [COORDINATES.index(c) for c in body.coordinates]
        dep = [k for k in range(6) if k not in free and np.any(A[:, k] != 0.0)]
        if len(dep) != A.shape[0] or abs(np.linalg.det(A[:, dep])) < 1e-12:
            raise RailhuntInputError(f"{desc.source}: the pivots of {body.name!r} do not fix its "
                                     f"{', '.join(COORDINATES[k] for k in dep)}")
        sol = np.linalg.solve(A[:, dep], C - A[:, free] @ T[body_ix][free])
        for r, k in enumerate(dep):
            T[body_ix, k] = sol[r]
    return coords, T, joints


def _point_row(r, axis):
    """Row of the map u (6) → displacement of the point at lever r along ``axis``: u + θ × r."""
    row = np.zeros(6)
    row[axis] = 1.0
    rx, ry, rz = r
    if axis == 0:
        row[4], row[5] = rz, -ry
    elif axis == 1:
        row[5], row[3] = rx, -rz
    else:
        row[3], row[4] = ry, -rx
    return row


def _joint_load_rows(desc, joints):
    """λ_z of each joint from its follower's equations: rows (n_joint, 6) on (M a − F)."""
    out = np.zeros((len(joints), 6))
    by_body = {}
    for j, (e, b, r) in enumerate(joints):
        by_body.setdefault(b, []).append((j, r))
    for b, items in by_body.items():
        body = desc.bodies[b]
        free = [COORDINATES.index(c) for c in body.coordinates]
        rows = [k for k in range(6) if k not in free]
        Gm = np.zeros((6, 3 * len(items)))            # unit force at joint k along axis → (F, r × F)
        for col, (j, r) in enumerate(items):
            for ax in range(3):
                f = np.zeros(3)
                f[ax] = 1.0
                Gm[:3, 3 * col + ax] = f
                Gm[3:, 3 * col + ax] = np.cross(r, f)
        R = np.linalg.pinv(Gm[rows])                  # least norm where the joints are redundant
        for col, (j, r) in enumerate(items):
            out[j, rows] = R[3 * col + 2]
    return out


def _rail_states(desc: VehicleDescription) -> list:
    """(name, unit, doc, owner) of the rail masses' displacements of a flexible track, per
    wheelset in the order of the rail channels (railhunt.track.table.RAIL_CHANNELS)."""
    ft = desc.flexible_track
    if ft is None:
        return []
    out = []
    for i, ws in enumerate(desc.wheelsets):
        if ws.formulation == "rigid":
            raise RailhuntInputError(f"{desc.source}: a flexible track needs wheelsets whose contact leaves them "
                                     f"free vertically and in roll; {ws.name} has contact formulation 'rigid' "
                                     "(give 'elastic', e.g. --contact elastic for the Y25)")
        for c, channel in enumerate(RAIL_CHANNELS):
            if ft.support(channel) is None:
                continue
            side, direction = channel.split("_")
            coord = "y" if direction == "lateral" else "z"
            out.append((f"{ws.name}_rail_{side}_{coord}", "m",
                        f"{direction} displacement of the {side} rail under {ws.name} (flexible track)", ("rail", i, c)))
    return out


def assemble(desc: VehicleDescription, *, creep: bool = True, friction: bool = True, cache: bool = True) -> Assembly:
    """Turn a description into the kernel's arrays (module docstring)."""
    
    n_ws = len(desc.wheelsets)
    states = []
    # 1.–2. coordinates and rates
    coords = []                                       # (name, unit, doc, kind, owner)
    for i, ws in enumerate(desc.wheelsets):
        for c in ws.coordinates:
            doc = "spin perturbation about the axle" if c == "pitch" else _COORD_DOC[c]
            coords.append((f"{ws.name}_{c}", _COORD_UNIT[c], f"{ws.name} {doc}", ("ws", i, c)))
    blk_coords, T, joints = _block_maps(desc)
    for b, c in blk_coords:
        body = desc.bodies[b]
        coords.append((f"{body.name}_{c}", _COORD_UNIT[c], f"{body.name} {_COORD_DOC[c]}", ("bb", b, c)))
    n_q = len(coords)
    index = {}
    for k, (name, unit, doc, owner) in enumerate(coords):
        states.append((name, unit, doc))
        index[owner] = k
    for k, (name, unit, doc, owner) in enumerate(coords):
        states.append((f"{name}_rate", _RATE_UNIT[unit], f"rate of {doc}"))
        index[("rate",) + owner] = n_q + k
    kinds = [0] * n_q + [1] * n_q
    # 3. first-order states
    for i, ws in enumerate(desc.wheelsets):
        if "pitch" not in ws.coordinates:
            index[("spin", i)] = len(states)
            states.append((f"{ws.name}_spin_rate", "rad/s", f"{ws.name} spin speed minus V/r0"))
            kinds.append(2)
    el_state = {}
    for k, e in enumerate(desc.elements):
        unit = "N m" if e.kind == "centre_pivot" else "N"
        if e.kind == "series_spring_damper":
            el_state[k] = len(states)
            states.append((f"s_{e.name}", "m", f"damper displacement of {e.name}"))
            kinds.append(2)
        elif e.kind in ("kolsch", "centre_pivot", "side_bearer"):
            el_state[k] = len(states)
            states.append((f"K_{e.name}", unit, f"Kolsch friction state of {e.name}"))
            kinds.append(2)
    friction_idx = [el_state[k] for k, e in enumerate(desc.elements) if e.kind in ("kolsch", "centre_pivot", "side_bearer")]
    k0 = friction_idx[0] if friction_idx else len(states)
    if friction_idx and friction_idx != list(range(k0, k0 + len(friction_idx))):
        raise RailhuntInputError(f"{desc.source}: series spring–dampers must come after the friction elements")
    # 4. free vertical position and roll of elastic wheelsets
    free_zr = [i for i, ws in enumerate(desc.wheelsets) if ws.formulation != "rigid"]
    extra = []
    for i in free_zr:
        ws = desc.wheelsets[i]
        for c in ("z", "roll"):
            extra.append((f"{ws.name}_{c}", _COORD_UNIT[c], f"{ws.name} {_COORD_DOC[c]}", ("ws", i, c)))

    def add_coordinates(group):
        # the group's positions, then their rates, each block contiguous as the kernel reads them
        for name, unit, doc, owner in group:
            index[owner] = len(states)
            states.append((name, unit, doc))
            kinds.append(0)
        for name, unit, doc, owner in group:
            index[("rate",) + owner] = len(states)
            states.append((f"{name}_rate", _RATE_UNIT[unit], f"rate of {doc}"))
            kinds.append(1)

    add_coordinates(extra)
    # 5. rail masses of a flexible track (docs/equations.md §T7), per wheelset and rail channel
    rails = _rail_states(desc)
    add_coordinates(rails)
    extra = extra + rails
    qpairs = np.array([(index[o], index[("rate",) + o]) for o in [c[3] for c in coords] + [e[3] for e in extra]],
                      dtype=np.int64).reshape(-1, 2)

    # wheelsets
    tables = _kernel_tables(desc, cache)
    keys = list(tables)
    n_rows = max(t[1].shape[0] for t in tables.values())
    n_cols = max(t[1].shape[1] for t in tables.values())
    tab = np.zeros((len(keys), n_rows, n_cols))
    for k, key in enumerate(keys):
        arr = tables[key][1]
        tab[k, :arr.shape[0], :arr.shape[1]] = arr
    iw = -np.ones((n_ws, G.N_IW), dtype=np.int64)
    rw = np.zeros((n_ws, G.N_RW))
    aux_names = []
    for i, ws in enumerate(desc.wheelsets):
        for c, col, rcol in (("x", G.IW_X, G.IW_XD), ("y", G.IW_Y, G.IW_YD), ("yaw", G.IW_YAW, G.IW_YAWD),
                             ("z", G.IW_Z, G.IW_ZD), ("roll", G.IW_ROLL, G.IW_ROLLD), ("pitch", G.IW_PITCH, G.IW_SPIN)):
            if ("ws", i, c) in index:
                iw[i, col] = index[("ws", i, c)]
                iw[i, rcol] = index[("rate", "ws", i, c)]
        if ("spin", i) in index:
            iw[i, G.IW_SPIN] = index[("spin", i)]
        key = (ws.contact, ws.formulation)
        table, arr, y0, dy, ylim, n0, r0 = tables[key]
        iw[i, G.IW_FORM] = W.FORMULATIONS[ws.formulation]
        iw[i, G.IW_TAB] = keys.index(key)
        iw[i, G.IW_AUX] = len(aux_names)
        iw[i, G.IW_GYRO] = G.GYRO_BODY_EULER if ws.gyroscopic == "body_euler" else G.GYRO_AXISYMMETRIC
        iw[i, G.IW_ROLL_LEVER] = 1 if ws.roll_moment_lever == "full" else 0
        iw[i, G.IW_SPIN_MOMENT] = 1 if ws.spin_moment else 0
        rw[i, G.RW_M] = ws.mass
        rw[i, G.RW_IX], rw[i, G.RW_IY], rw[i, G.RW_IZ] = ws.inertia
        rw[i, G.RW_RC0] = r0
        rw[i, G.RW_N0] = n0
        rw[i, G.RW_MU] = ws.friction_coefficient
        rw[i, G.RW_DAMP] = ws.normal_damping
        rw[i, G.RW_DAMP_LAW] = W.DAMPING_LAWS[ws.normal_damping_law]
        rw[i, G.RW_Y0], rw[i, G.RW_DY], rw[i, G.RW_N] = y0, dy, arr.shape[0]
        rw[i, G.RW_YLIM] = ylim
        rw[i, G.RW_SHEAR] = ws.shear_modulus
        rw[i, G.RW_CURVE_LEVER] = ws.curve_yaw_lever
        rw[i, G.RW_HALF_DISTANCE] = (ws.contact_half_distance if ws.contact_half_distance is not None
                                     else _nominal_half_distance(arr, ws.formulation, y0, dy))
        for side in ("left", "right"):
            for name, unit in zip(WHEEL_AUX, WHEEL_AUX_UNITS):
                aux_names.append((f"{ws.name}_{side}_{name}", unit))

    # block bodies
    n_bb = len(desc.bodies)
    bb = np.zeros((max(n_bb, 0), 4))
    for b, body in enumerate(desc.bodies):
        bb[b] = (body.mass,) + tuple(body.inertia)
    n_blk = len(blk_coords)
    blk = np.array([(index[("bb", b, c)], index[("rate", "bb", b, c)]) for b, c in blk_coords],
                   dtype=np.int64).reshape(-1, 2)
    M = np.zeros((n_blk, n_blk))
    for b in range(n_bb):
        Mb = np.diag([bb[b, 0]] * 3 + list(bb[b, 1:]))
        M += T[b].T @ Mb @ T[b]
    minv = block_inverse(M) if n_blk else np.zeros((0, 0))

    # elements
    body_ix = {ws.name: i for i, ws in enumerate(desc.wheelsets)}
    body_ix.update({b.name: n_ws + k for k, b in enumerate(desc.bodies)})
    body_ix["track"] = -1
    n_el = len(desc.elements)
    ie = -np.ones((n_el, G.N_IE), dtype=np.int64)
    re = np.zeros((n_el, G.N_RE))
    for k, e in enumerate(desc.elements):
        if e.kind in _RECORDED:
            ie[k, G.IE_AUX_D] = len(aux_names)
            ie[k, G.IE_AUX_F] = len(aux_names) + 1
            aux_names += [(f"{e.name}_displacement", "m"), (f"{e.name}_force", "N")]
    joint_of = {}
    ji = np.zeros((len(joints), 2), dtype=np.int64)
    for j, (e, b, r) in enumerate(joints):
        base = e.name[:-len("_roll")] if e.name.endswith("_roll") else e.name
        joint_of[base] = j
        ji[j] = (b, len(aux_names))
        aux_names.append((f"{base}_load", "N"))
    jr = _joint_load_rows(desc, joints) if joints else np.zeros((0, 6))
    for k, e in enumerate(desc.elements):
        if e.kind == "side_bearer":
            ie[k, G.IE_AUX_F] = len(aux_names)
            aux_names.append((f"{e.name}_load", "N"))
    all_bodies = list(desc.wheelsets) + list(desc.bodies)
    for k, e in enumerate(desc.elements):
        a = body_ix[e.bodies[0]]
        b = body_ix[e.bodies[1]] if len(e.bodies) > 1 else -1
        ie[k, G.IE_KIND] = _KIND_CODE[e.kind]
        ie[k, G.IE_A] = a
        ie[k, G.IE_B] = b
        ie[k, G.IE_DIR] = (("roll", "pitch", "yaw").index(e.direction) if e.kind == "centre_pivot"
                           else "xyz".index(e.direction))
        if k in el_state:
            ie[k, G.IE_STATE] = el_state[k]
            if el_state[k] in friction_idx:
                ie[k, G.IE_REF] = el_state[k] - k0
        pa = np.subtract(e.points[0], all_bodies[a].position)
        pb = np.subtract(e.points[1], all_bodies[b].position) if b >= 0 else np.asarray(e.points[1], float)
        re[k, G.RE_PA:G.RE_PA + 3] = pa
        re[k, G.RE_PB:G.RE_PB + 3] = pb
        pr = e.params
        if e.kind in ("spring", "damper", "spring_damper"):
            vals = (pr.get("stiffness", 0.0), pr.get("damping", 0.0), pr.get("preload", 0.0))
        elif e.kind == "vector_damper":
            vals = (pr["damping"],) + tuple(np.subtract(e.points[1], e.points[0]))
        elif e.kind == "series_spring_damper":
            vals = (pr["stiffness"], pr["damping"])
        elif e.kind == "kolsch":
            vals = (pr["c_stick"], pr["c_slip"], pr["friction_force"], pr["sharpness"], pr["clearance_low"],
                    pr["clearance_high"], pr["impact_stiffness"])
        elif e.kind == "clearance":
            vals = (pr["low"], pr["high"], pr["impact_stiffness"])
        elif e.kind == "side_bearer":
            vals = (pr["preload"], pr["stiffness"], pr["travel"], pr["damping"], pr["friction_coefficient"],
                    pr["stick_stiffness"], pr["impact_stiffness"], pr["sharpness"])
        elif e.kind == "centre_pivot":
            radius = pr["radius_yaw"] if e.direction == "yaw" else pr["radius_roll_pitch"]
            vals = (radius, pr["friction_coefficient"], pr["stick_stiffness"], pr["sharpness"])
            base = e.name.rsplit("_", 1)[0]
            ie[k, G.IE_JOINT] = joint_of[base]
        else:   # pendulum: gravity moment m g (z_cg − h_support) θx
            body = all_bodies[a]
            vals = (body.mass * desc.gravity * (body.position[2] - pr["support_height"]),)
        re[k, G.RE_P:G.RE_P + len(vals)] = vals
        prev = desc.elements[k - 1] if k > 0 else None
        same = (prev is not None and prev.kind not in ("centre_pivot", "pendulum") and e.kind not in ("centre_pivot", "pendulum")
                and prev.bodies == e.bodies and prev.points == e.points)
        ie[k, G.IE_SAME] = 1 if same else 0
    aux_names += [("min_normal_force", "N"), ("speed", "m/s")]
    ft = desc.flexible_track
    for i, ws in enumerate(desc.wheelsets):     # after the speed: the outputs of a rigid track keep their places
        if ft is None:
            break
        for c, channel in enumerate(RAIL_CHANNELS):
            sup = ft.support(channel)
            if sup is None:
                continue
            iw[i, G.IW_RAIL + c] = index[("rail", i, c)]
            iw[i, G.IW_RAIL_RATE + c] = index[("rate", "rail", i, c)]
            rw[i, G.RW_RAIL + 3 * c:G.RW_RAIL + 3 * c + 3] = (sup.mass, sup.stiffness, sup.damping)
        iw[i, G.IW_RAIL_AUX] = len(aux_names)
        for channel in RAIL_CHANNELS:
            aux_names.append((f"{ws.name}_rail_{channel}_wheel_force", "N"))

    g = np.zeros(G.N_GLOBAL)
    g[G.G_GRAVITY] = desc.gravity
    g[G.G_NITER] = desc.normal_iterations
    g[G.G_CREEP_ON] = 1.0 if creep else 0.0
    g[G.G_FRICTION_ON] = 1.0 if friction else 0.0
    g[G.G_BODY_AXES] = 1.0 if desc.link_moments == "body_axes" else 0.0
    g[G.G_CURVE_REFS] = 1.0 if desc.curve_geometry == "every_body" else 0.0
    g[G.G_K0] = k0
    g[G.G_NK] = len(friction_idx)
    g[G.G_AUX_MIN] = [n for n, _ in aux_names].index("min_normal_force")
    g[G.G_AUX_SPEED] = [n for n, _ in aux_names].index("speed")
    g[G.G_RAILS] = 1.0 if rails else 0.0
    nz = np.argwhere(T != 0.0)
    tsp = np.ascontiguousarray(nz, dtype=np.int64).reshape(-1, 3)
    tsv = np.ascontiguousarray(T[tuple(nz.T)], dtype=float) if nz.size else np.zeros(0)
    bpos = np.array([(b.position[0], b.position[2]) for b in all_bodies], dtype=float).reshape(-1, 2)
    comps = ("x", "y", "z", "roll", "pitch", "yaw")
    bref = np.array([(n_ws + b, comps.index(c)) for b, c in blk_coords], dtype=np.int64).reshape(-1, 2)
    return Assembly(description=desc, g=g, tab=tab, tmat=np.ascontiguousarray(T), tsp=tsp, tsv=tsv, bpos=bpos,
                    bref=bref, minv=minv, mass_matrix=M, bb=bb,
                    blk=blk, iw=iw, rw=rw, ie=ie, re=re, jr=jr, ji=ji, qpairs=qpairs, states=states,
                    kinds=np.array(kinds), aux_names=aux_names, tables={k: tables[k][0] for k in keys})
