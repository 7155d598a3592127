"""The contact points of each wheel, as the wagon's kernel uses them (docs/equations.md §W1, §W7).

A rigid contact table (:mod:`railhunt.contact.table`) gives, for each lateral displacement y of
the wheelset, the point where each wheel touches its rail and, where the wheel's gap has a
second local minimum, that second point and its gap. This module turns it into

* **point slots** (:func:`point_slots`): per wheel two slots, each following one contact zone of
  the wheel (tread, flange root, flange) continuously in y, with its normal gap at the rigid
  pose, radius, angle, lateral lever, Kalker coefficients and Hertz constant. At a jump of the
  rigid contact point both points exist on both sides of the jump, so every column of a slot
  is continuous across it; the elastic formulation interpolates them linearly.
* **the elastic-equilibrium table** (:func:`elastic_equilibrium_table`): the wheelset pressed
  onto its rails by a vertical load, both points of a wheel sharing it by their Hertz
  approaches. Its lift and roll and its load-weighted point properties replace the rigid
  table's in the rigid formulation: a jump is spread over the lateral distance in which the
  second point's gap closes by the Hertz approach — a few hundredths of a millimetre at the
  flange, where the gap closes fast, more at a nearly conformal tread — sized by physics, with
  every column spread together.
"""
from __future__ import annotations

import itertools
import math

import numpy as np

from railhunt.errors import RailhuntInputError

#: columns of a point slot, in kernel order (railhunt.vehicle.kernel.T_E_*), SI units
SLOT_COLUMNS = ("gap", "radius", "angle", "lever", "f11", "f22", "f23", "f33", "hertz")   # kernel adds the gap slope
SLOT_UNITS = ("m", "m", "rad", "m", "N", "N", "N m", "N m^2", "N/m^1.5")
#: gap given to an empty slot [m]: far beyond any Hertz approach, so it never touches
NO_POINT_GAP = 1.0
_CREEP_EXPONENTS = {"f11": 2.0 / 3.0, "f22": 2.0 / 3.0, "f23": 1.0, "f33": 4.0 / 3.0}   # seed eq. (3)


def _hertz_from_table(table, side, prefix=""):
    """Hertz constant per row [N/m^1.5] of the primary (or a prefixed) point.

    The table's own column where it has one (N/mm^1.5), else from the point's curvatures
    (:func:`railhunt.contact.hertz.hertz_constant`, with the table's floor of nearly conformal
    contacts).
    """
    from railhunt.contact.hertz import hertz_constant as hertz_c

    col = f"{prefix}hertz_constant_{side}"
    if col in table.data:
        return np.asarray(table[col], dtype=float) * 1e3 ** 1.5
    g = float(table.attrs["shear_modulus_Pa"])
    nu = float(table.attrs["poisson"])
    r = np.asarray(table[f"{prefix}radius_{side}"]) * 1e-3
    kx = np.cos(np.asarray(table[f"{prefix}wheel_contact_angle_{side}"])) / r
    ky = (np.asarray(table[f"{prefix}wheel_curvature_{side}"]) + np.asarray(table[f"{prefix}rail_curvature_{side}"])) * 1e3
    ky = np.maximum(ky, float(table.attrs.get("min_curvature_ratio", 0.03)) * kx)
    return hertz_c(kx, ky, 2.0 * g * (1.0 + nu), nu)


def _raw_points(table, side):
    """Primary and second point of one wheel per row: dicts of arrays (SI), NaN where none."""
    sgn = 1.0 if side == "left" else -1.0
    y = np.asarray(table.y) * 1e-3
    prim = {
        "gap": np.zeros_like(y),
        "radius": np.asarray(table[f"radius_{side}"]) * 1e-3,
        "angle": np.asarray(table[f"contact_angle_{side}"], dtype=float),
        "lever": sgn * (np.asarray(table[f"contact_Y_{side}"]) * 1e-3 - y),
        "hertz": _hertz_from_table(table, side),
        "wheel_y": np.asarray(table[f"wheel_contact_y_{side}"], dtype=float),
    }
    for f in ("f11", "f22", "f23", "f33"):
        prim[f] = np.asarray(table[f"{f}_{side}"], dtype=float)
    ang2 = np.asarray(table[f"second_contact_angle_{side}"], dtype=float)
    if f"second_normal_gap_{side}" in table.data:
        gap2 = np.asarray(table[f"second_normal_gap_{side}"]) * 1e-3
    else:   # a vertical gap only: across locally flat surfaces the normal gap is g cos γ
        gap2 = np.asarray(table[f"second_gap_{side}"]) * 1e-3 * np.cos(ang2)
    sec = {
        "gap": gap2,
        "radius": np.asarray(table[f"second_radius_{side}"]) * 1e-3,
        "angle": ang2,
        "lever": sgn * (np.asarray(table[f"second_Y_{side}"]) * 1e-3 - y),
        "wheel_y": np.asarray(table[f"second_wheel_y_{side}"], dtype=float),
    }
    if f"second_f11_{side}" in table.data:
        for f in ("f11", "f22", "f23", "f33"):
            sec[f] = np.asarray(table[f"second_{f}_{side}"], dtype=float)
        sec["hertz"] = _hertz_from_table(table, side, "second_")
    else:
        # Doubt, written down: without the second point's own curvatures the table gives no
        # ellipse there; the primary point's coefficients of the same row stand in for it.
        for f in ("f11", "f22", "f23", "f33", "hertz"):
            sec[f] = prim[f].copy()
    return prim, sec


def point_slots(table, side: str = "left") -> np.ndarray:
    """The two point slots of one wheel on the table's grid, continuous in y.

    Parameters
    ----------
    table : ContactTable
        Rigid contact table (rolled) with its second-point columns.
    side : {"left", "right"}

    Returns
    -------
    ndarray, shape (n, 2, 9)
        Per row and slot the :data:`SLOT_COLUMNS` in SI units; an empty slot has the gap
        :data:`NO_POINT_GAP` and the other slot's values elsewhere (so interpolation stays
        finite).

    Notes
    -----
    Rows are visited outwards from y = 0; a point keeps the slot of the point nearest to it
    on the wheel (profile coordinate) in the previous row, so that a slot follows one contact
    zone and its columns interpolate linearly between rows. A point that appears takes the
    free slot.
    """
    prim, sec = _raw_points(table, side)
    n = prim["gap"].size
    keys = SLOT_COLUMNS
    out = np.empty((n, 2, len(keys)))
    wy = np.full((n, 2), np.nan)                 # wheel profile coordinate of each slot's point
    centre = int(np.argmin(np.abs(np.asarray(table.y))))
    order = list(range(centre, n)) + list(range(centre - 1, -1, -1))
    for k in order:
        pts = [prim]
        if np.isfinite(sec["gap"][k]) and np.isfinite(sec["wheel_y"][k]):
            pts.append(sec)
        prev = k - 1 if k > centre else (k + 1 if k < centre else None)
        best, best_cost = None, math.inf
        for perm in itertools.permutations(range(2), len(pts)):
            cost = 0.0
            if prev is not None:
                for p, slot in zip(pts, perm):
                    if np.isfinite(wy[prev, slot]):
                        cost += abs(p["wheel_y"][k] - wy[prev, slot])
                    else:
                        cost += 5.0      # prefer continuing a zone to opening a slot [mm]
            if cost < best_cost:
                best, best_cost = perm, cost
        filled = set()
        for p, slot in zip(pts, best):
            out[k, slot] = [p[c][k] for c in keys]
            wy[k, slot] = p["wheel_y"][k]
            filled.add(slot)
        for slot in {0, 1} - filled:
            out[k, slot] = out[k, 1 - slot]
            out[k, slot, 0] = NO_POINT_GAP
    if not np.all(np.isfinite(out)):
        bad = np.argwhere(~np.isfinite(out))[0]
        raise RailhuntInputError(f"contact table: non-finite {keys[bad[2]]} of the {side} wheel at y = "
                                 f"{table.y[bad[0]]:.3f} mm")
    # between two rows the wheel must keep a point that exists at both: else, where the contact
    # jumps, the table lost the point it jumps from or to (its second point is missing) and an
    # elastic wheel would find no rail under it inside that interval
    present = out[:, :, 0] < NO_POINT_GAP
    carried = np.any(present[:-1] & present[1:], axis=1)
    if not np.all(carried):
        k = int(np.argmin(carried))
        raise RailhuntInputError(
            f"contact table: the {side} wheel's contact jumps between y = {table.y[k]:.3f} and "
            f"{table.y[k + 1]:.3f} mm without a second point on both sides of the jump; recompute the "
            "table with a larger second-point gap")
    return out


def _wheel_pose_terms(slots, roll, sign):
    """Normal components and levers (mirrored frame) of every slot at the rigid pose."""
    ny = -np.sin(slots[..., 2])
    nz = np.cos(slots[..., 2])
    r = slots[..., 1]
    bt = slots[..., 3]
    sphi = sign * np.sin(roll)[:, None]
    cphi = np.cos(roll)[:, None]
    bw = (bt - r * sphi) / cphi
    ry = bw * cphi + r * sphi
    rz = bw * sphi - r * cphi
    return ny, nz, ry, rz


def elastic_equilibrium(slots_left, slots_right, roll, load, tol=1e-13, max_iter=60):
    """Wheelset sunk into its rails under a vertical load, both points of a wheel sharing it.

    Parameters
    ----------
    slots_left, slots_right : ndarray, shape (n, 2, 9)
        :func:`point_slots` of both wheels (the right one in its mirrored frame).
    roll : ndarray, shape (n,)
        Rigid roll of the wheelset [rad].
    load : float
        Total vertical load on the two wheels [N].

    Returns
    -------
    dz, dphi : ndarray (n,)
        Vertical position [m] and roll [rad] relative to the rigid pose.
    normal : ndarray, shape (n, 2 wheels, 2 slots)
        Normal force of every point [N].

    Notes
    -----
    Same approach as the kernel's elastic formulation (eqs. §W7): δ = −g − n·(Δz e_z + Δφ e_x × r),
    N = C δ^1.5; here solved for Δz, Δφ so that each wheel carries half the vertical load
    (Newton, vectorised over the rows). Doubt, written down: in running the split between the
    wheels follows the dynamics; it matters here only through the approach, δ ∝ N^(2/3), i.e.
    for the width over which a jump is spread, and a zero roll moment cannot be asked for: a
    steep flange normal has a roll moment of the same sign as the other wheel's.
    """
    terms = [_wheel_pose_terms(slots_left, roll, 1.0), _wheel_pose_terms(slots_right, roll, -1.0)]
    gaps = [slots_left[..., 0], slots_right[..., 0]]
    hertz = [slots_left[..., 8], slots_right[..., 8]]
    n = roll.size
    # start from the approach of the primary point at half the load
    c0 = 0.5 * (hertz[0][:, 0] + hertz[1][:, 0])
    dz = -(0.5 * load / c0) ** (2.0 / 3.0)
    dphi = np.zeros(n)

    def evaluate(dz, dphi):
        res = np.zeros((n, 2))
        jac = np.zeros((n, 2, 2))
        normals = np.zeros((n, 2, 2))
        for w, sgn in ((0, 1.0), (1, -1.0)):
            ny, nz, ry, rz = terms[w]
            # d(approach)/d(Δz) and d(approach)/d(Δφ) (the roll mirrored for the right wheel)
            a_z = -nz
            a_p = -sgn * (-ny * rz + nz * ry)
            delta = -gaps[w] + a_z * dz[:, None] + a_p * dphi[:, None]
            dpos = np.where(delta > 0.0, delta, 0.0)
            nf = hertz[w] * dpos ** 1.5
            dn = 1.5 * hertz[w] * np.sqrt(dpos)
            normals[:, w] = nf
            res[:, w] = np.sum(nf * nz, axis=1) - 0.5 * load
            jac[:, w, 0] = np.sum(dn * a_z * nz, axis=1)
            jac[:, w, 1] = np.sum(dn * a_p * nz, axis=1)
        return res, jac, normals

    for _ in range(max_iter):
        res, jac, normals = evaluate(dz, dphi)
        if np.max(np.abs(res)) < tol * load:
            break
        step = np.linalg.solve(jac, -res[..., None])[..., 0]
        # damp steps that would lift both wheels off (the Hertz law is one-sided)
        dz = dz + np.clip(step[:, 0], -1e-4, 1e-4)
        dphi = dphi + np.clip(step[:, 1], -1e-4, 1e-4)
    else:
        worst = float(np.max(np.abs(res)))
        raise RailhuntInputError(f"elastic equilibrium of the contact table did not converge (residual {worst:.3g} N)")
    return dz, dphi, normals


def _single_point_sink(slots_left, slots_right, roll, load, normals):
    """Reference height (Δz, Δφ) taken out of the loaded wheelset's potential height.

    A wheel's potential under its vertical load W/2 is (W/2) h + E: its height h and the Hertz
    energy its points store, E = Σ_j (2/5) N_j δ_j (∫ C δ^1.5 dδ; Johnson, Contact Mechanics
    §4.2), so its potential height is h + 2E/W. For point j of a wheel alone to carry W/2 it
    needs N_j = W/(2 n_z,j) and the approach δ_j = (N_j/C_j)^(2/3), i.e. a vertical motion of the
    wheel at that point of −δ_j/n_z,j and the stored energy (2/5) N_j δ_j: a potential height
    −δ_j/n_z,j + (2/5) δ_j/n_z,j that depends only on that point's angle and Hertz constant.
    With the points' shares w_j = N_j / ΣN of the shared equilibrium (:func:`elastic_equilibrium`)
    each wheel's reference is Σ_j w_j (that height) − 2E/W (E of the shared points), and
    Σ_j w_j (Δz + Δφ e_j) = reference, e_j the roll lever of point j, fixes (Δz, Δφ). Where one
    point carries the load the reference is the shared equilibrium's own potential height, so the
    loaded table is the rigid one there; across a jump the gap the second point closes is not
    taken out (closing it is what spreads the jump), and the energy term makes −W·lift' the
    loaded wheelset's lateral normal force (virtual work): issue 7 measured +0.86 kN/mm (an
    outward force) at the centre of the tread jump when the gap was taken out with the sink,
    against −1.5 kN/mm of the elastic formulation (docs/seed-comparison.md §1).
    """
    n = roll.size
    a = np.zeros((n, 2, 2))
    rhs = np.zeros((n, 2))
    for w, (slots, sgn) in enumerate(((slots_left, 1.0), (slots_right, -1.0))):
        ny, nz, ry, rz = _wheel_pose_terms(slots, roll, sgn)
        e = sgn * (ry - ny / nz * rz)            # vertical motion of the point per unit roll
        share = normals[:, w] / np.sum(normals[:, w], axis=1)[:, None]
        alone = 0.5 * load / nz
        delta = (alone / slots[..., 8]) ** (2.0 / 3.0)
        sink = -delta / nz
        # stored Hertz energy per unit of the wheel's load: alone, and shared as it is
        energy_alone = 0.4 * delta / nz
        hertz = np.maximum(slots[..., 8], 1e-300)
        energy_shared = 0.4 * np.sum(normals[:, w] * (normals[:, w] / hertz) ** (2.0 / 3.0), axis=1) / (0.5 * load)
        a[:, w, 0] = 1.0
        a[:, w, 1] = np.sum(share * e, axis=1)
        rhs[:, w] = np.sum(share * (sink + energy_alone), axis=1) - energy_shared
    sol = np.linalg.solve(a, rhs[..., None])[..., 0]
    return sol[:, 0], sol[:, 1]


def elastic_equilibrium_table(slots_left, slots_right, lift, roll, load, nominal_load):
    """Lift, roll and per-wheel single-point columns of the wheelset pressed by ``load``.

    Parameters
    ----------
    slots_left, slots_right : ndarray (n, 2, 9)
        :func:`point_slots` of both wheels.
    lift, roll : ndarray (n,)
        Rigid lift [m] and roll [rad].
    load : float
        Total vertical load on the wheelset's two contacts [N] (2 × the static wheel load ×
        the spreading factor of the parameter file).
    nominal_load : float
        N0 [N] at which the slots' creep coefficients hold.

    Returns
    -------
    lift, roll : ndarray (n,)
        Of the loaded wheelset [m], [rad].
    columns : dict of side → dict with radius [m], angle [rad], lever [m], f11…f33
        One effective point per wheel: radius and lever weighted by the points' longitudinal
        creep coefficients, the angle of their resultant normal force, the creep coefficients
        the sum of the points' at their loads (seed eq. 3), referred to N0 at the wheel's total
        load.
    """
    dz, dphi, normals = elastic_equilibrium(slots_left, slots_right, roll, load)
    ref_z, ref_phi = _single_point_sink(slots_left, slots_right, roll, load, normals)
    cols = {}
    for w, (side, slots) in enumerate((("left", slots_left), ("right", slots_right))):
        nf = normals[:, w]
        total = np.sum(nf, axis=1)
        if np.any(total <= 0.0):
            k = int(np.argmax(total <= 0.0))
            raise RailhuntInputError(f"contact table: the {side} wheel carries no load at row {k} of the "
                                     "elastic equilibrium")
        # creep coefficients of each point at its load (seed eq. 3), and their sum referred to N0
        # at the wheel's total load, so that the kernel's scaling with the total load returns it
        fj = {}
        for j, f in enumerate(("f11", "f22", "f23", "f33")):
            e = _CREEP_EXPONENTS[f]
            fj[f] = slots[..., 4 + j] * (nf / nominal_load) ** e
        c = {f: np.sum(v, axis=1) * (nominal_load / total) ** _CREEP_EXPONENTS[f] for f, v in fj.items()}
        # radius and lever weighted by the points' longitudinal creep coefficients: then the
        # single point's longitudinal creep force f11·(1 − r/r0) and its yaw moment equal the sum of
        # the points' in the linear range (a weighting by load would overstate the point of larger
        # radius, whose coefficient grows only as N^(2/3)); the angle is that of the resultant
        # normal force
        w11 = fj["f11"] / np.sum(fj["f11"], axis=1)[:, None]
        c["radius"] = np.sum(w11 * slots[..., 1], axis=1)
        c["lever"] = np.sum(w11 * slots[..., 3], axis=1)
        c["angle"] = np.arctan2(np.sum(nf * np.sin(slots[..., 2]), axis=1), np.sum(nf * np.cos(slots[..., 2]), axis=1))
        cols[side] = c
    # Only the sharing of the load between two points spreads a jump; the potential height of a
    # single point (its Hertz approach and stored energy, which on a flange vary quickly with the
    # angle) is taken out again, so that away from the jumps the table is the rigid one and its
    # normal the rail's (eqs. §W1), and across a jump −W·lift' is the shared points' lateral force
    return lift + dz - ref_z, roll + dphi - ref_phi, cols
