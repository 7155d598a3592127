"""REFERENCE (tests only): the hand-written Y25 wagon model as it was before vehicles were
assembled from descriptions: its parameter vector, carbody map and mass matrix around the
hand-written kernel (tests/reference/y25_kernel.py). The assembled Y25 must reproduce it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from railhunt.errors import RailhuntInputError
from railhunt.vehicle import layout as L
from railhunt.vehicle.assembly import block_inverse
from railhunt.vehicle.parameters import WagonParameters, load_parameters
from railhunt.vehicle.tables import kernel_table
from railhunt.vehicle.wagon import static_wheel_load, wagon_contact_table
from reference import y25_kernel as K


# --- bogie–carbody block ---------------------------------------------------------------------------
def carbody_map(params: WagonParameters) -> np.ndarray:
    """T (5×9): carbody (y, z, roll, pitch, yaw) from (y, z, roll, yaw) of both bogies and carbody roll.

    The carbody hangs on the two pivots (spherical joints at height h_p, at ±l_c): seed eq. (11)
    with the pivots where they are (docs/equations.md §B1).
    """
    g = params.geometry
    lc = g.half_pivot_distance
    db = g.pivot_height - params.bogie.cg_height
    dc = g.pivot_height - params.carbody.cg_height
    T = np.zeros((5, 9))
    # y_c = ½(y5 − d_b φ5 + y6 − d_b φ6) + d_c φ_c
    T[0, 0], T[0, 2], T[0, 4], T[0, 6], T[0, 8] = 0.5, -0.5 * db, 0.5, -0.5 * db, dc
    T[1, 1], T[1, 5] = 0.5, 0.5                      # z_c = ½(z5 + z6)
    T[2, 8] = 1.0                                    # roll
    T[3, 1], T[3, 5] = -0.5 / lc, 0.5 / lc           # χ_c = (z6 − z5)/(2 l_c)
    # ψ_c = (y5 − d_b φ5 − y6 + d_b φ6)/(2 l_c)
    T[4, 0], T[4, 2], T[4, 4], T[4, 6] = 0.5 / lc, -0.5 * db / lc, -0.5 / lc, 0.5 * db / lc
    return T


def block_mass_matrix(params: WagonParameters, T: np.ndarray) -> np.ndarray:
    """M_B = diag(bogies) + Tᵀ diag(carbody) T (9×9) [kg, kg m]."""
    b, c = params.bogie, params.carbody
    mb = np.diag([b.mass, b.mass, b.inertia_roll, b.inertia_yaw] * 2 + [0.0])
    mc = np.diag([c.mass, c.mass, c.inertia_roll, c.inertia_pitch, c.inertia_yaw])
    return mb + T.T @ mc @ T


# --- the model --------------------------------------------------------------------------------------
@dataclass
class HandWrittenWagon:
    """The 25-DOF wagon, ready for the compiled kernel.

    Parameters
    ----------
    params : WagonParameters, optional
        Default: the embedded empty Y25 wagon.
    table : ContactTable, optional
        Default: computed (and cached) from ``params.contact``.
    creep, friction : bool
        Switch the creep forces and all dry friction off (for energy checks); with friction off
        the Kolsch elements act as their slip springs C_g only.
    normal_iterations : int
        Fixed-point iterations between normal and creep forces (docs/equations.md §W5).
    formulation : {"rigid", "elastic"}, optional
        Wheel–rail contact formulation; default ``params.contact.formulation``.
    """

    params: WagonParameters = None
    table: object = None
    creep: bool = True
    friction: bool = True
    normal_iterations: int = 2
    formulation: str = None
    p: np.ndarray = field(init=False, repr=False)
    tab: np.ndarray = field(init=False, repr=False)
    tmat: np.ndarray = field(init=False, repr=False)
    minv: np.ndarray = field(init=False, repr=False)
    aux: np.ndarray = field(init=False, repr=False)
    work: np.ndarray = field(init=False, repr=False)
    ref: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        if self.params is None:
            self.params = load_parameters()
        if self.table is None:
            self.table = wagon_contact_table(self.params)
        if self.formulation is None:
            self.formulation = self.params.contact.formulation
        if self.formulation not in ("rigid", "elastic"):
            raise RailhuntInputError(f"contact formulation must be 'rigid' or 'elastic', got {self.formulation!r}")
        if self.formulation != self.params.contact.formulation:   # the parameters say what runs
            self.params = self.params.replace(**{"contact.formulation": self.formulation})
        # the elastic formulation measures its gaps from the raw rigid pose
        spread = (self.params.contact.rigid_spreading_load * 2.0 * static_wheel_load(self.params)
                  if self.formulation == "rigid" else 0.0)
        self.tab, y0, dy, ymax = kernel_table(self.table, symmetric=True, spreading_load=spread)
        self.tmat = carbody_map(self.params)
        self.mass_matrix = block_mass_matrix(self.params, self.tmat)
        self.minv = block_inverse(self.mass_matrix)
        self.p = self._parameter_vector(y0, dy, ymax)
        self.aux = np.zeros(L.N_AUX)
        self.work = np.zeros(128)
        self.ref = np.zeros((5, K.N_FRICTION))

    def _parameter_vector(self, y0, dy, ymax) -> np.ndarray:
        P = self.params
        p = np.zeros(K.N_PARAM)
        w, b, c, g = P.wheelset, P.bogie, P.carbody, P.geometry
        p[K.P_MW], p[K.P_IWX], p[K.P_IWY], p[K.P_IWZ], p[K.P_HW] = w.mass, w.inertia_roll, w.inertia_pitch, w.inertia_yaw, w.cg_height
        p[K.P_MB], p[K.P_IBX], p[K.P_IBZ], p[K.P_HB] = b.mass, b.inertia_roll, b.inertia_yaw, b.cg_height
        p[K.P_MC], p[K.P_ICX], p[K.P_ICY], p[K.P_ICZ], p[K.P_HC] = c.mass, c.inertia_roll, c.inertia_pitch, c.inertia_yaw, c.cg_height
        p[K.P_R0], p[K.P_B0], p[K.P_LW], p[K.P_LC] = g.wheel_radius, g.half_tape_circle_distance, g.half_wheelbase, g.half_pivot_distance
        p[K.P_AF], p[K.P_AS], p[K.P_HP], p[K.P_HA] = g.half_suspension_spacing, g.half_side_bearer_spacing, g.pivot_height, g.primary_height
        for d, direction in enumerate((P.primary.longitudinal, P.primary.lateral, P.primary.vertical)):
            p[K.P_CH + d] = direction.c_stick
            p[K.P_CG + d] = direction.c_slip
            p[K.P_FD + d] = direction.friction_force
        p[K.P_CLX], p[K.P_CLY], p[K.P_CLZ] = (P.primary.longitudinal.clearance, P.primary.lateral.clearance,
                                              P.primary.vertical.clearance)
        p[K.P_SHARP], p[K.P_KCLEAR] = P.primary.sharpness, P.primary.impact_stiffness
        pv = P.pivot
        p[K.P_MU_PIV], p[K.P_RPIV_XY], p[K.P_RPIV_Z], p[K.P_KPIV] = pv.friction_coefficient, pv.radius_roll_pitch, pv.radius_yaw, pv.stick_stiffness
        sb = P.side_bearer
        p[K.P_SB_F0], p[K.P_SB_K], p[K.P_SB_TRAVEL] = sb.preload, sb.stiffness, sb.travel
        p[K.P_SB_C], p[K.P_SB_MU], p[K.P_SB_KH] = sb.damping, sb.friction_coefficient, sb.stick_stiffness
        p[K.P_MU] = P.contact.friction_coefficient
        p[K.P_N0] = float(self.table.attrs.get("normal_load_N", static_wheel_load(P)))
        p[K.P_G] = P.gravity.g
        i0 = int(np.argmin(np.abs(np.arange(self.tab.shape[0]) * dy + y0)))
        p[K.P_RC0] = self.tab[i0, K.T_SIDE + K.T_RADIUS]
        p[K.P_NITER] = self.normal_iterations
        p[K.P_CREEP_ON] = 1.0 if self.creep else 0.0
        p[K.P_FRICTION_ON] = 1.0 if self.friction else 0.0
        p[K.P_TAB_Y0], p[K.P_TAB_DY], p[K.P_TAB_N] = y0, dy, self.tab.shape[0]
        p[K.P_YLIM] = ymax - dy
        p[K.P_FORMULATION] = K.ELASTIC if self.formulation == "elastic" else K.RIGID
        p[K.P_CONTACT_DAMPING] = P.contact.normal_damping
        p[K.P_CONTACT_DAMPING_LAW] = 0.0 if P.contact.normal_damping_law == "hunt_crossley" else 1.0
        return p

    @property
    def n_state(self) -> int:
        """Length of the state vector (84 rigid, 100 elastic)."""
        return L.n_state(self.formulation)

    def state_table(self):
        """(name, unit, description) of every state, in state order."""
        return L.state_table(self.formulation)

    # -- evaluation -------------------------------------------------------------------------------
    def args(self, speed_t, speed_v):
        """The kernel's ``args`` tuple for a speed profile (knots [s], [m/s])."""
        return (self.p, self.tab, np.ascontiguousarray(speed_t, dtype=float),
                np.ascontiguousarray(speed_v, dtype=float), self.minv, self.tmat, self.aux, self.work, self.ref)

    def rhs(self, t, x, speed=25.0, compiled=True):
        """dx/dt at one state for a constant speed [m/s] (compiled kernel or plain Python)."""
        dxdt = np.zeros(self.n_state)
        args = self.args([0.0], [speed])
        self.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
        fn = K.wagon_eval if compiled else _python_kernel()
        fn(t, np.asarray(x, dtype=float), dxdt, *args)
        return dxdt

    def auxiliary(self, t, x, speed=25.0):
        """The kernel's auxiliary outputs at one state (a copy of ``aux``)."""
        self.rhs(t, x, speed)
        return self.aux.copy()

    def place_wheelsets(self, x, dy) -> np.ndarray:
        """A copy of state ``x`` with every wheelset moved laterally by ``dy`` [m].

        Elastic formulation: each wheelset's vertical position and roll follow the rigid pose
        at its new y, keeping its sink into the rails (so the wheels neither lift nor dig in).
        """
        x = np.array(x, dtype=float)
        h = self.p[K.P_TAB_DY]
        for i in range(L.N_WHEELSETS):
            y_old = x[L.ws(i, 1)]
            x[L.ws(i, 1)] = y_old + dy
            if self.formulation == "elastic":
                for col, dcol, j in ((K.T_LIFT, K.T_DLIFT, 0), (K.T_ROLL, K.T_DROLL, 1)):
                    old = K._hermite.py_func(self.tab, *K._table_position.py_func(y_old, self.p), h, col, dcol)[0]
                    new = K._hermite.py_func(self.tab, *K._table_position.py_func(y_old + dy, self.p), h, col, dcol)[0]
                    x[L.E_Q + 2 * i + j] += new - old
        return x

    def zero_state(self) -> np.ndarray:
        """Centred wagon at rest; elastic: wheelsets at their rigid pose (not yet sunk in)."""
        return np.zeros(self.n_state)

    def static_equilibrium(self, speed=10.0, tol=1e-9):
        """The centred wagon settled under gravity and preloads (friction states K = 0).

        The static loads are carried by the slip springs C_g (model notes); K = 0 picks one of
        the equilibria that dry friction allows. The vertical coordinates of the bogies are
        solved first (the only ones a symmetric wagon moves); if the accelerations do not
        vanish then (an asymmetric wagon), all positions except the spin angles are solved.

        Returns
        -------
        ndarray
            The state vector at equilibrium.
        """
        from scipy.optimize import least_squares

        x = self.zero_state()
        g = self.params.gravity.g
        cg = self.params.primary.vertical.c_slip
        load = (self.params.bogie.mass + 0.5 * self.params.carbody.mass) * g
        for b in range(2):
            x[L.bogie(b, 1)] = -load / (4.0 * cg)
        elastic = self.formulation == "elastic"

        def acc(k):          # index of the acceleration of position state k
            return L.N_DOF + k if k < L.N_DOF else k + (L.E_QD - L.E_Q)

        # symmetric wagon: bogie heights, wheelset x (and, elastic, the wheelsets' heights: they
        # sink into the rails by the Hertz approach) and the steady spin rates (spin creep
        # brakes the wheels slightly, so steady rolling needs a small longitudinal creepage)
        sym = [L.bogie(0, 1), L.bogie(1, 1)] + [L.ws(i, 0) for i in range(4)]
        if elastic:
            sym += [L.E_Q + 2 * i for i in range(4)]
        spin = [L.N_DOF + L.ws(i, 2) for i in range(4)]

        def residual(vals, idx, rates):
            xx = x.copy()
            xx[idx] = vals[:len(idx)]
            xx[rates] = vals[len(idx):]
            d = self.rhs(0.0, xx, speed)
            return np.concatenate([d[[acc(k) for k in idx]], d[[L.N_DOF + L.ws(i, 2) for i in range(4)]]])

        def solve(idx):
            v0 = np.concatenate([x[idx], x[spin]])
            sol = least_squares(residual, v0, args=(idx, spin), xtol=1e-15, ftol=1e-15, gtol=1e-15)
            x[idx] = sol.x[:len(idx)]
            x[spin] = sol.x[len(idx):]
            d = self.rhs(0.0, x, speed)
            return max(np.max(np.abs(d[L.N_DOF:L.N_MECH])), np.max(np.abs(d[L.E_QD:]), initial=0.0))

        worst = solve(sym)
        if worst > tol:
            idx = [k for k in range(L.N_DOF) if k not in [L.ws(i, 2) for i in range(4)]]
            if elastic:
                idx += list(range(L.E_Q, L.E_QD))
            worst = solve(idx)
            if worst > 1e3 * tol:
                raise RailhuntInputError(f"no static equilibrium found (largest acceleration {worst:.3g})")
        return x

    def energy(self, x, speed) -> float:
        """Mechanical energy [J] of the conservative model (creep and friction off): kinetic
        energy of all bodies in the moving frame plus elastic and gravitational potential.

        Used to check the equations (docs/equations.md §E); with dissipation on it is just a
        diagnostic.
        """
        return float(_energy(self, np.asarray(x, dtype=float), float(speed)))


def _python_kernel():
    """The kernel as plain Python (``.py_func``), with its callees also as plain Python."""
    import reference.y25_kernel as kmod
    return _PyKernel(kmod)


class _PyKernel:
    """Runs ``wagon_eval`` uncompiled: swaps the module's jitted helpers for their py_funcs."""

    def __init__(self, kmod):
        self.kmod = kmod

    def __call__(self, *args):
        import reference.y25_kernel as kmod
        names = [n for n in dir(kmod) if hasattr(getattr(kmod, n), "py_func")]
        saved = {n: getattr(kmod, n) for n in names}
        try:
            for n in names:
                setattr(kmod, n, saved[n].py_func)
            return saved["wagon_eval"].py_func(*args)
        finally:
            for n, f in saved.items():
                setattr(kmod, n, f)


def _energy(model: HandWrittenWagon, x: np.ndarray, speed: float) -> float:
    P = model.params
    q = x[:L.N_DOF]
    qd = x[L.N_DOF:L.N_MECH]
    tab = model.tab
    p = model.p
    w = P.wheelset
    g = P.gravity.g
    e = 0.0
    zs, phis = [], []
    for i in range(4):
        ti, ts = K._table_position.py_func(q[L.ws(i, 1)], p)
        z, dz, _ = K._hermite.py_func(tab, ti, ts, p[K.P_TAB_DY], K.T_LIFT, K.T_DLIFT)
        phi, dphi, _ = K._hermite.py_func(tab, ti, ts, p[K.P_TAB_DY], K.T_ROLL, K.T_DROLL)
        zs.append(z)
        phis.append(phi)
        yd = qd[L.ws(i, 1)]
        e += 0.5 * w.mass * (qd[L.ws(i, 0)] ** 2 + yd ** 2 + (dz * yd) ** 2)
        # spin: ½ I_y (Ω² − Ω0²) with Ω = V/r_c0 + χ̇ (Ω0 = V/r_c0 at the speed of the check)
        om0 = speed / model.p[K.P_RC0]
        e += 0.5 * w.inertia_roll * (dphi * yd) ** 2 + 0.5 * w.inertia_pitch * ((om0 + qd[L.ws(i, 2)]) ** 2 - om0 ** 2)
        e += 0.5 * w.inertia_yaw * qd[L.ws(i, 3)] ** 2
        e += w.mass * g * z
    qb = q[16:25]
    qbd = qd[16:25]
    e += 0.5 * qbd @ model.mass_matrix @ qbd
    uc = model.tmat @ qb
    e += P.bogie.mass * g * (qb[1] + qb[5]) + P.carbody.mass * g * uc[1]
    e -= 0.5 * P.carbody.mass * g * (P.carbody.cg_height - P.geometry.pivot_height) * uc[2] ** 2
    # elastic energy of the primary springs and stops: from the kernel's element displacements
    model.rhs(0.0, x, 1.0)
    aux = model.aux
    kcl = P.primary.impact_stiffness
    dirs = (P.primary.longitudinal, P.primary.lateral, P.primary.vertical)
    for i in range(4):
        lx = 1.0 if i % 2 == 0 else -1.0
        for s in range(2):
            for d in range(3):
                dd = aux[L.AUX_PRIMARY + ((2 * i + s) * 3 + d) * 2]
                e += 0.5 * dirs[d].c_slip * dd ** 2
                c = dirs[d].clearance
                lo, hi = {0: ((-np.inf, c) if lx > 0 else (-c, np.inf)), 1: (-c, c), 2: (-c, np.inf)}[d]
                pen = dd - hi if dd > hi else (dd - lo if dd < lo else 0.0)
                e += 0.5 * kcl * pen ** 2
    # yaw of the wheelsets against the normal forces: the contact geometry is tabulated at zero
    # yaw, so the yaw moment of the normal forces, −k·ψ to first order, enters as ½·k·ψ²
    kyaw = L.WHEEL_AUX.index("normal_yaw_moment")
    for i in range(4):
        mz = sum(aux[L.AUX_WHEEL + (2 * i + s) * L.AUX_PER_WHEEL + kyaw] for s in range(2))
        e -= 0.5 * mz * q[L.ws(i, 3)]
    # side bearers: ∫ force dδ (spring part only; damping and friction are off in energy checks)
    sb = P.side_bearer
    for k in range(4):
        f = aux[L.AUX_BEARER_LOAD + k]
        delta = (f - sb.preload) / sb.stiffness if f > 0 else -sb.preload / sb.stiffness
        # elastic part only valid within the travel (energy checks stay inside it)
        e += sb.preload * delta + 0.5 * sb.stiffness * delta ** 2
    return e
