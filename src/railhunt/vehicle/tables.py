"""Contact tables as the kernel reads them: from wheel and rail profiles (rolled by
:mod:`railhunt.contact`, cached on disk) or from an RSGEO file, for each contact formulation.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from railhunt.errors import RailhuntInputError
from railhunt.vehicle import wheel_contact as W


def _cache_dir() -> Path:
    base = os.environ.get("RAILHUNT_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "railhunt")
    return Path(base)


def profile_contact_table(wheel, rail, inclination, gauge, tape_circle_distance, wheel_radius, y_max, dy,
                          nominal_load, shear_modulus, poisson_ratio, *, cache: bool = True):
    """The rolled contact table of a wheel and rail profile pair (cached on disk by its inputs).

    Parameters
    ----------
    wheel, rail : str
        Built-in profile names or profile files.
    inclination : float
        N of the rail inclination 1:N [-] (40 for 1:40; 0: the rail profile is upright or already
        inclined); the table's attribute ``rail_inclination``.
    gauge, tape_circle_distance, wheel_radius : float
        Track gauge, tape-circle distance, nominal rolling radius [m].
    y_max, dy : float
        Largest lateral displacement and grid step of the table [m].
    nominal_load : float
        N0 [N] at which the Hertz and Kalker coefficients are computed.
    shear_modulus, poisson_ratio : float
        G [Pa] and ν [-] of the wheel and rail steel.
    """
    from railhunt.contact.geometry import TrackGeometry
    from railhunt.contact.table import ContactTable, contact_table
    from railhunt.profiles import builtin_profile

    key = dict(wheel=wheel, rail=rail, rail_inclination=inclination, gauge=gauge, y_max=y_max, dy=dy,
               shear_modulus=shear_modulus, poisson_ratio=poisson_ratio, r0=wheel_radius,
               b0=0.5 * tape_circle_distance, n0=nominal_load, version=6)
    for prof in ("wheel", "rail"):
        path = Path(key[prof])
        if path.is_file():
            key[prof + "_sha"] = hashlib.sha256(path.read_bytes()).hexdigest()
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    cfile = _cache_dir() / f"contact_{digest}.npz"
    if cache and cfile.is_file():
        try:
            table = ContactTable.load_npz(cfile)
            # the built-in rail comes inclined and its geometry's own inclination is 0: say the track's
            table.attrs["rail_inclination"] = float(inclination)
            return table
        except Exception:       # a corrupt cache entry is recomputed
            pass
    wheel_p = builtin_profile(wheel, "wheel")
    if rail.lower() == "uic60":
        rail_p = builtin_profile(rail, "rail", inclination=inclination)
        inclination = 0.0       # the built-in rail comes inclined
    else:
        rail_p = builtin_profile(rail, "rail")
    d_mm = 2000.0 * wheel_radius
    geom = TrackGeometry(gauge=1000.0 * gauge, inclination=inclination,
                         tape_circle_distance=1000.0 * tape_circle_distance,
                         diameter_left=d_mm, diameter_right=d_mm)
    table = contact_table(wheel_p, rail_p, geom, y_max=1000.0 * y_max, dy=1000.0 * dy,
                          normal_load=nominal_load, shear_modulus=shear_modulus, poisson=poisson_ratio)
    table.attrs["rail_inclination"] = float(key["rail_inclination"])
    if cache:
        try:
            cfile.parent.mkdir(parents=True, exist_ok=True)
            table.save_npz(cfile)
        except OSError:
            pass
    return table


def kernel_table(table, symmetric: bool = True, spreading_load: float = 0.0, tread_model: str = "two_ellipse"):
    """Contact table → (array (n, kernel.N_TABLE_COLS) in SI, y0 [m], dy [m], y_max [m]).

    Columns (:mod:`kernel` ``T_*``): the wheelset's lift and roll with their node slopes (for
    the cubic Hermite interpolation of the rigid formulation), one contact point per wheel
    (radius, angle, lateral lever, creep coefficients), and for the elastic formulation two
    point slots per wheel (:func:`railhunt.vehicle.contact_points.point_slots`).

    Lift is taken relative to the centred wheelset. With ``symmetric`` (same profiles and
    diameters on both sides) the table is made exactly mirror-symmetric in floating point:
    lift(−y) = lift(y), roll(−y) = −roll(y), right(y) = left(−y), averaging the two computed
    halves, so that a centred wagon stays exactly centred. Node derivatives of lift and roll
    are central differences (one-sided at the ends).

    ``spreading_load`` [N] > 0 replaces the rigid table's lift, roll and single points by those
    of the wheelset pressed onto its rails by that total vertical load, both points of a wheel
    sharing it by their Hertz approaches (:func:`~railhunt.vehicle.contact_points.elastic_equilibrium_table`):
    a rigid table has kinks where the contact point jumps, which make the inertia of the
    constrained motion (m·z''·ẏ²) impulsive; the loaded wheelset spreads each jump over the
    distance in which the second point's gap closes by the Hertz approach, every column
    together. 0 keeps the raw rigid table.

    ``tread_model`` (:data:`railhunt.contact.conformal.TREAD_MODELS`): ``"two_ellipse"`` leaves the
    coupling columns (``T_COUPLING``) zero, each point its own Hertz contact; ``"mutual_influence"``
    writes per wheel the distance between its two points and the table's contact modulus E*, for
    the elastic formulation's coupled approaches (docs/contact-conformal.md).
    """
    from railhunt.vehicle.contact_points import elastic_equilibrium_table, point_slots

    y = np.asarray(table.y, dtype=float) * 1e-3
    n = y.size
    dy = (y[-1] - y[0]) / (n - 1)
    if not np.allclose(np.diff(y), dy, rtol=1e-9, atol=1e-12):
        raise RailhuntInputError("contact table grid is not uniform")
    lift = table["lift"] * 1e-3
    roll = np.asarray(table["roll"], dtype=float)
    cols = {}
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        cols[side] = [table[f"radius_{side}"] * 1e-3,
                      np.asarray(table[f"contact_angle_{side}"], dtype=float),
                      sgn * (table[f"contact_Y_{side}"] * 1e-3 - y),
                      table[f"f11_{side}"], table[f"f22_{side}"], table[f"f23_{side}"], table[f"f33_{side}"]]
    slots = {side: point_slots(table, side) for side in ("left", "right")}
    if symmetric:
        if n % 2 == 0 or abs(y[0] + y[-1]) > 1e-12:
            raise RailhuntInputError("a symmetric contact table needs a grid symmetric about y = 0")
        k = np.arange(n) - n // 2
        y = k * dy                                       # exact mirror grid
        lift = 0.5 * (lift + lift[::-1])
        roll = 0.5 * (roll - roll[::-1])
        left = [0.5 * (a + b[::-1]) for a, b in zip(cols["left"], cols["right"])]
        right = [a[::-1].copy() for a in left]
        cols = {"left": left, "right": right}
        # slots: the left wheel's, mirrored (averaging could mix two zones' points)
        slots["right"] = slots["left"][::-1].copy()
    if spreading_load > 0.0:
        n0 = float(table.attrs["normal_load_N"])
        lift, roll, eq = elastic_equilibrium_table(slots["left"], slots["right"], lift, roll, spreading_load, n0)
        if symmetric:   # the equilibrium is mirror-symmetric up to rounding: make it exact
            lift = 0.5 * (lift + lift[::-1])
            roll = 0.5 * (roll - roll[::-1])
            eq["right"] = {key: v[::-1].copy() for key, v in eq["left"].items()}
        for side in ("left", "right"):
            e = eq[side]
            cols[side] = [e["radius"], e["angle"], e["lever"], e["f11"], e["f22"], e["f23"], e["f33"]]
    i0 = int(np.argmin(np.abs(y)))
    lift = lift - lift[i0]
    arr = np.zeros((n, W.N_TABLE_COLS))
    arr[:, W.T_LIFT] = lift
    arr[:, W.T_ROLL] = roll
    arr[:, W.T_DLIFT] = np.gradient(lift, dy)
    arr[:, W.T_DROLL] = np.gradient(roll, dy)
    if symmetric:   # np.gradient's central differences are mirror-exact; pin the centre node
        arr[i0, W.T_DLIFT] = 0.0
    for s, side in enumerate(("left", "right")):
        for j, col in enumerate(cols[side]):
            arr[:, W.T_SIDE + s * W.T_PER_SIDE + j] = col
        for slot in range(2):
            c0 = W.T_ELASTIC + (2 * s + slot) * W.T_PER_POINT
            arr[:, c0:c0 + W.T_E_DGAP] = slots[side][:, slot, :]
            gap = slots[side][:, slot, 0]
            # node slopes of the gap where the point exists on both neighbours (else flat: an
            # absent point's gap is a placeholder, far from any contact)
            dgap = np.gradient(gap, dy)
            near = gap < 1e-2
            ok = near & np.concatenate([[True], near[:-1]]) & np.concatenate([near[1:], [True]])
            arr[:, c0 + W.T_E_DGAP] = np.where(ok, dgap, 0.0)
    if _tread_model_code(tread_model):
        from railhunt.contact.conformal import contact_modulus
        e_star = contact_modulus(float(table.attrs["shear_modulus_Pa"]), float(table.attrs["poisson"]))
        for s, side in enumerate(("left", "right")):
            c = W.T_COUPLING + s * W.T_PER_COUPLING
            arr[:, c + W.T_C_DIST] = tread_point_distance(slots[side])
            arr[:, c + W.T_C_ESTAR] = e_star
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise RailhuntInputError(f"contact table has a non-finite value at y = {y[bad[0]]:.5f} m")
    return np.ascontiguousarray(arr), float(y[0]), float(dy), float(y[-1])


def _tread_model_code(name):
    from railhunt.contact.conformal import TREAD_MODELS
    if name not in TREAD_MODELS:
        raise RailhuntInputError(f"tread_model must be one of {', '.join(TREAD_MODELS)}, got {name!r}")
    return TREAD_MODELS[name]


def tread_point_distance(slots):
    """Distance [m] between the two point slots of a wheel on every row (docs/contact-conformal.md).

    Parameters
    ----------
    slots : ndarray, shape (n, 2, 9)
        :func:`~railhunt.vehicle.contact_points.point_slots` of one wheel (SI).

    Returns
    -------
    ndarray (n,)
        ``hypot(Δ lever, Δ radius)``: the points are at (lever, −radius) in the wheelset frame,
        the rail points within the normal gap (micrometres) of them. On a row where a slot is
        empty (its columns copy the other's, distance 0) the distance of the nearest row with
        both points is carried, so that the linear interpolation between rows never sees a
        spurious short distance; 0 only on a wheel that never has two points (no coupling).
    """
    from railhunt.vehicle.contact_points import NO_POINT_GAP
    d = np.hypot(slots[:, 0, 3] - slots[:, 1, 3], slots[:, 0, 1] - slots[:, 1, 1])
    both = np.all(slots[:, :, 0] < NO_POINT_GAP, axis=1) & (d > 0.0)
    if not np.any(both):
        return np.zeros(d.size)
    rows = np.nonzero(both)[0]
    nearest = rows[np.abs(np.arange(d.size)[:, None] - rows[None, :]).argmin(axis=1)]
    return np.where(both, d, d[nearest])


def contact_kernel_table(spec, formulation, desc, wheel_load, cache=True):
    """One contact of a description as a kernel table for a formulation.

    Returns (ContactTable or None, array, y0 [m], dy [m], y_lim [m], nominal load [N], r0 [m]).
    """
    v = spec.values
    n0 = wheel_load if v.get("nominal_load", "static") == "static" else float(v["nominal_load"])
    if spec.kind == "conical":
        if formulation != "rigid":
            raise RailhuntInputError(f"{desc.source}: contact {spec.name!r}: a conical contact is rigid")
        arr, y0, dy, ylim = conical_table(v["conicity"], v["wheel_radius"], v["half_gauge"], v["f11"], v["f22"],
                                          v.get("f23", 0.0), v.get("f33", 0.0), v["y_max"], v["dy"])
        return None, arr, y0, dy, ylim, n0, v["wheel_radius"]
    if spec.kind == "rsgeo":
        path = _resolve(desc, v["file"])
        if formulation == "table_reference":
            arr, y0, dy, ylim, r0 = reference_spline_table(path)
            return None, arr, y0, dy, ylim, n0, r0
        from railhunt.contact.rsgeo import rsgeo_table
        kw = {k: v[k] for k in ("shear_modulus",) if k in v}
        if "poisson_ratio" in v:
            kw["poisson"] = v["poisson_ratio"]
        table = rsgeo_table(path, nominal_load=n0, **kw)
    else:
        if formulation == "table_reference":
            raise RailhuntInputError(f"{desc.source}: contact {spec.name!r}: the table_reference formulation "
                                     "needs an RSGEO table (kind = 'rsgeo')")
        table = profile_contact_table(
            wheel=_resolve(desc, v["wheel"]), rail=_resolve(desc, v["rail"]), inclination=v["rail_inclination"],
            gauge=v["gauge"], tape_circle_distance=v["tape_circle_distance"], wheel_radius=v["wheel_radius"],
            y_max=v["y_max"], dy=v["dy"], nominal_load=n0, shear_modulus=v["shear_modulus"],
            poisson_ratio=v["poisson_ratio"], cache=cache)
    spread = v.get("rigid_spreading_load", 0.0) * 2.0 * n0 if formulation == "rigid" else 0.0
    tread = v.get("tread_model", "two_ellipse")
    if _tread_model_code(tread) and formulation != "elastic":
        raise RailhuntInputError(f"{desc.source}: contact {spec.name!r}: tread_model = {tread!r} needs the elastic "
                                 f"formulation, not {formulation!r}")
    n0_table = float(table.attrs.get("normal_load_N", n0))
    arr, y0, dy, ymax = kernel_table(table, symmetric=True, spreading_load=spread, tread_model=tread)
    i0 = int(np.argmin(np.abs(np.arange(arr.shape[0]) * dy + y0)))
    return table, arr, y0, dy, ymax - dy, n0_table, arr[i0, W.T_SIDE + W.T_RADIUS]


def _resolve(desc, name):
    p = Path(name)
    if not p.is_absolute() and desc.base is not None and (desc.base / p).is_file():
        return str(desc.base / p)
    return name


def reference_spline_table(path):
    """An RSGEO file as the one-wheel spline table of the table_reference formulation.

    Every column is GSL's natural cubic spline in η (as DYTSI reads it: ``README.md`` beside the
    table), stored as its polynomial on each interval. Returns (array, η0, dη, η_lim, r̄0) with
    η_lim = |first η| (DYTSI's derailment limit) and r̄0 the rolling radius at η = 0.
    """
    from scipy.interpolate import CubicSpline

    from railhunt.contact.rsgeo import read_rsgeo
    data, _ = read_rsgeo(path)
    eta = data["eta"]
    cols = ("normal_force", "delta", "a", "b", "a_w", "r_w", "c11", "c22", "c23", "penetration")
    arr = np.zeros((eta.size, W.R_N_COLS))
    arr[:, 0] = eta
    for q, name in enumerate(cols):
        sp = CubicSpline(eta, data[name], bc_type="natural")
        arr[:-1, 1 + 4 * q:5 + 4 * q] = sp.c.T
        arr[-1, 1 + 4 * q:5 + 4 * q] = sp.c[:, -1]        # last knot: the last interval's polynomial
    dy = (eta[-1] - eta[0]) / (eta.size - 1)
    r0 = float(CubicSpline(eta, data["r_w"], bc_type="natural")(0.0))
    return arr, float(eta[0]), float(dy), float(abs(eta[0])), r0




def conical_table(conicity, wheel_radius, half_gauge, f11, f22, f23, f33, y_max, dy):
    """The textbook coned wheelset as a rigid contact table (Wickens 1965; Klingel 1883).

    Rolling radii r0 ± λ y on the left and right wheel, the contact points on the tape circles
    (±b0), a vertical normal, no lift and no roll: the creepages are Kalker's first-order ones
    with no gravitational stiffness, the model of Wickens' closed form. Creep coefficients are
    constant (linear creep when the wheelset's friction coefficient is infinite).

    Parameters
    ----------
    conicity : float
        λ [-].
    wheel_radius, half_gauge : float
        r0 and b0 [m].
    f11, f22, f23, f33 : float
        Kalker's coefficients of one wheel [N], [N], [N m], [N m²] at the nominal load.
    y_max, dy : float
        Half range and step of the table [m].

    Returns
    -------
    (array, y0 [m], dy [m], y_lim [m])
    """
    n = 2 * int(round(y_max / dy)) + 1
    y = (np.arange(n) - n // 2) * dy
    arr = np.zeros((n, W.N_TABLE_COLS))
    for s, sgn in enumerate((1.0, -1.0)):
        b = W.T_SIDE + s * W.T_PER_SIDE
        arr[:, b + W.T_RADIUS] = wheel_radius + sgn * conicity * y
        arr[:, b + W.T_LEVER] = half_gauge
        arr[:, b + W.T_F11] = f11
        arr[:, b + W.T_F22] = f22
        arr[:, b + W.T_F23] = f23
        arr[:, b + W.T_F33] = f33
        for slot in range(2):                # no elastic points: every gap far open
            arr[:, W.T_ELASTIC + (2 * s + slot) * W.T_PER_POINT + W.T_E_GAP] = 1.0
    return arr, float(y[0]), float(dy), float(y[-1] - dy)
