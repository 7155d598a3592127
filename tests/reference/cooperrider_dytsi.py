"""An independent reference implementation of DYTSI's ``CooperriderOrthogonalModel`` (a test oracle).

A literal transcription of ``tests/data/cooperrider/MODEL.md`` (DYTSI commit 8c3d6003, DTU, LGPL-3;
the model as coded, oddities included) on the RSGEO table beside it. It exists so that the vehicle
railhunt assembles from a description can be compared with it, right-hand side against right-hand
side, at many sampled states. It therefore uses nothing of ``railhunt.vehicle`` (nor of railhunt at
all): plain numpy and scipy, one formula per line, each with the section of MODEL.md it comes from.
It is written for clarity, not speed (about 0.5 ms per right-hand side).

Conventions (MODEL.md §0–§1): track-following frame, x forward, y to the left, z up; 66 first-order
states in DYTSI's order, deviations from the nominal position; the wheelset's spin state β [rad/s]
is its spin speed minus v/r̄0. Every sum over left and right is formed as (left + right) so that the
left–right mirror of a state gives the mirror of its right-hand side bit for bit (:func:`mirror`).

Doubts, written down:

* MODEL.md §2 says the static deflections come from a Brent search "exact for linear springs"; here
  they are P/k in closed form. GSL's Brent step is a secant step, exact for a linear function up to
  rounding, so the two agree to rounding.
* With R = 1e99 m (the default, as the XML has it) every 1/R term is ~1e-99 rather than 0: it is lost
  in rounding wherever it is added to a non-zero value, but it leaves, e.g., a lateral acceleration
  of v²/R ~ 1e-96 m/s² at the centred state. ``radius=math.inf`` gives exact zeros.
* The all-zero state is not an equilibrium of the wheelsets (MODEL.md §8.11): each carries
  2·N0 cos δ0 − (2 P_p + m g) = 104.4 N of normal force too much plus 2 × 22.1 N of spin creep force
  upward, 148.6 N in all. :meth:`CooperriderDytsi.static_state` settles it (the whole car rises
  5.2e-8 m); linearising there or at the all-zero state moves the linear critical speed by 0.02 m/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline, PPoly

__all__ = ["CooperriderDytsi", "Derailment", "STATE_NAMES", "STATE_UNITS", "BODIES", "mirror",
           "DEFAULT_TABLE"]

DEFAULT_TABLE = Path(__file__).resolve().parents[1] / "data" / "cooperrider" / "RSGEO_S1002_UIC60_1in40.dat"

#: g [m/s²], Component.h (MODEL.md §6, §8.6: the 9.82 of WheelSetComponent.cpp is never used)
GRAVITY = 9.81

#: The seven bodies in DYTSI's state order (MODEL.md §1).
BODIES = ("carbody", "frame1", "frame2", "wheelset1", "wheelset2", "wheelset3", "wheelset4")

#: First state index of each body (MODEL.md §1 state table).
OFFSET = {"carbody": 0, "frame1": 10, "frame2": 20,
          "wheelset1": 30, "wheelset2": 39, "wheelset3": 48, "wheelset4": 57}

_RIGID_STATES = (("y", "m"), ("y_rate", "m/s"), ("z", "m"), ("z_rate", "m/s"), ("roll", "rad"),
                 ("roll_rate", "rad/s"), ("pitch", "rad"), ("pitch_rate", "rad/s"), ("yaw", "rad"),
                 ("yaw_rate", "rad/s"))
_WHEELSET_STATES = (("y", "m"), ("y_rate", "m/s"), ("z", "m"), ("z_rate", "m/s"), ("roll", "rad"),
                    ("roll_rate", "rad/s"), ("spin_rate", "rad/s"), ("yaw", "rad"), ("yaw_rate", "rad/s"))


def _state_table():
    names, units = [], []
    for body in BODIES:
        for coord, unit in (_WHEELSET_STATES if body.startswith("wheelset") else _RIGID_STATES):
            names.append(f"{body}_{coord}")
            units.append(unit)
    return tuple(names), tuple(units)


#: The 66 state names (``<body>_<coord>``, ``<body>_<coord>_rate``; β is ``wheelsetN_spin_rate``).
STATE_NAMES, STATE_UNITS = _state_table()
_INDEX = {name: i for i, name in enumerate(STATE_NAMES)}

#: States that change sign under the left–right mirror: lateral, roll and yaw and their rates.
_ODD = np.array([i for i, n in enumerate(STATE_NAMES)
                 if any(n.endswith(f"_{c}") or n.endswith(f"_{c}_rate") for c in ("y", "roll", "yaw"))])
_ODD_MASK = np.zeros(66, bool)
_ODD_MASK[_ODD] = True


def mirror(x):
    """The left–right mirror of a state (or of a state derivative).

    Parameters
    ----------
    x : array_like, shape (66,)
        A state in DYTSI order [m, rad, m/s, rad/s].

    Returns
    -------
    ndarray, shape (66,)
        The same state with y, φ, ψ and their rates of every body negated; z, χ, β unchanged.
    """
    m = np.array(x, dtype=float, copy=True)
    m[_ODD] = -m[_ODD]
    return m


class Derailment(RuntimeError):
    """A wheelset beyond the table: |y| > 0.017 m (MODEL.md §3 last item, §8.14)."""


@dataclass
class CriticalSpeed:
    """Linear critical speed from the eigenvalues of the Jacobian (see
    :meth:`CooperriderDytsi.linear_critical_speed`)."""

    speed: float                 #: critical speed v_c [m/s]
    frequency: float             #: frequency of the critical eigenvalue at v_c [Hz]
    eigenvalue: complex          #: the critical eigenvalue at v_c [1/s]
    dominant_body: str           #: body with the largest lateral amplitude in the mode
    lateral_amplitudes: dict = field(default_factory=dict)  #: |y| per body, largest = 1 [-]
    yaw_amplitudes: dict = field(default_factory=dict)      #: |ψ| per body, same scale [rad/m]
    bracket: tuple = ()          #: (v_lo, v_hi) of the final bisection interval [m/s]


class CooperriderDytsi:
    """DYTSI's Cooperrider full car (car body, 2 frames, 4 wheelsets, 66 states), as MODEL.md describes it.

    Parameters
    ----------
    table_path : str or os.PathLike
        The RSGEO contact table (default: the one shipped in ``tests/data/cooperrider/``).
    radius : float
        Curve radius R [m] (MODEL.md §0: straight track is R = 1e99 m; ``math.inf`` drops every
        1/R term exactly).
    cant : float
        Cant angle φ_se [rad] (MODEL.md §6; 0 on straight track).

    Notes
    -----
    All geometry and coefficients of MODEL.md §1–§5 are attributes under their MODEL.md names.
    """

    def __init__(self, table_path=DEFAULT_TABLE, radius=1e99, cant=0.0):
        self.radius = float(radius)
        self.cant = float(cant)
        self.g = GRAVITY

        # ---- MODEL.md §1: lengths [m], all [XML] except a_ws [code] -------------------------
        self.r0 = 0.425      # axle height: body heights only
        self.h1 = 0.0762
        self.h2 = 1.5584
        self.a = 0.75        # secondary links
        self.a_ws = 0.75     # the wheelset block's own a: primary links and curve terms (§8.8)
        self.l1 = 0.30
        self.l2 = 0.30
        self.l3 = 0.30
        self.v1 = 0.6488
        self.v2 = 0.30
        self.v3 = 0.30       # read, never used
        self.v4 = 0.3096
        self.u1 = 7.5
        self.u2 = 1.074      # also b of the curve terms (§4)
        self.x1 = 0.349
        self.s1 = 0.62
        self.s2 = 0.6584
        self.s3 = 0.68
        self.s4 = 0.759

        # ---- MODEL.md §1: masses [kg] and inertias [kg m²], [code] --------------------------
        self.m_car, self.Ix_car, self.Iy_car, self.Iz_car = 44388.0, 2.80e5, 5.0e5, 5.0e5
        self.m_frame, self.Ix_frame, self.Iy_frame, self.Iz_frame = 2918.9, 6780.0, 6780.0, 6780.0
        self.m_ws, self.Ix_ws, self.Iy_ws, self.Iz_ws = 1022.0, 678.0, 80.0, 678.0

        # ---- MODEL.md §2: stiffnesses [N/m] and dampings [N s/m], [XML] ---------------------
        self.k1, self.k2, self.k3 = 1.823e6, 3.646e6, 3.646e6
        self.k4, self.k5, self.k6 = 1.823e5, 3.333e5, 9.0335e5
        self.D1, self.D2, self.D6 = 2.0e4, 2.92e4, 1.66669e5
        self.D3 = self.D4 = self.D5 = 0.0   # primary vector dampers: zero (§8.9)

        # ---- MODEL.md §5: creep [code] ------------------------------------------------------
        self.G = 2.1e11 / (2 * (1 - 0.27))  # [Pa], as coded (§8.1), not E/(2(1+ν))
        self.mu = 0.15
        self.min_normal = 1.0               # MIN_RSGEO_NORMAL [N] (§3)

        # ---- MODEL.md §1: nominal centres of mass (x, y, z) [m], built as the code builds them --
        r0, h1, h2, u1, u2 = self.r0, self.h1, self.h2, self.u1, self.u2
        self.cog = np.array([
            [0.0, 0.0, r0 + h1 + h2],          # car body
            [u1, 0.0, r0 + h1],                # frame 1 (leading)
            [-u1, 0.0, r0 + h1],               # frame 2 (trailing)
            [u1 + u2, 0.0, r0],                # wheelset 1 (frame 1, τ = +1)
            [u1 - u2, 0.0, r0],                # wheelset 2 (frame 1, τ = −1)
            [-u1 + u2, 0.0, r0],               # wheelset 3 (frame 2, τ = +1)
            [-u1 - u2, 0.0, r0],               # wheelset 4 (frame 2, τ = −1)
        ])
        self.mass = np.array([self.m_car, self.m_frame, self.m_frame] + [self.m_ws] * 4)
        #: frame of each wheelset and τ (+1 leading, −1 trailing in its bogie), MODEL.md §1
        self.ws_frame = (1, 1, 2, 2)
        self.ws_tau = (1.0, -1.0, 1.0, -1.0)

        # ---- MODEL.md §2 end: static preloads [N] and deflections [m] -----------------------
        self.P_s = self.m_car * self.g / 4                          # each secondary vertical spring
        self.P_p = (self.m_car + 2 * self.m_frame) * self.g / 8     # each primary vertical spring
        self.deflection_s = self.P_s / self.k5
        self.deflection_p = self.P_p / self.k3

        self._build_links()
        self._read_table(table_path)

    # ------------------------------------------------------------------------------------------
    # MODEL.md §2: the 36 spring–damper pairs
    # ------------------------------------------------------------------------------------------
    def _build_links(self):
        """Points, axes and coefficients of MODEL.md §2's link table, left links first, then right."""
        a, l1, l2, l3 = self.a, self.l1, self.l2, self.l3
        h1, h2, s1, s2, s3, s4 = self.h1, self.h2, self.s1, self.s2, self.s3, self.s4
        v1, v2, v4, u1, u2, x1 = self.v1, self.v2, self.v4, self.u1, self.u2, self.x1
        aw = self.a_ws
        X, Y, Z = 0, 1, 2
        rows = {+1: [], -1: []}   # s = +1 left, −1 right
        for s in (+1, -1):
            for frame, sigma in ((1, 1.0), (2, -1.0)):
                # secondary lateral spring k4 + damper D2 along y, car (U) – frame (L)
                rows[s].append(dict(name=f"secondary lateral frame{frame}", U=0, L=frame,
                                    pU=(sigma * u1, s * (a + l1 + l2 + l3), -(h2 - s2)),
                                    pL=(0.0, s * (a + l1 + l2), s2), axis=Y, k=self.k4, D=self.D2,
                                    vector=False, preload=0.0))
                # secondary vertical spring k5 + damper D1 along z, preload P_s
                rows[s].append(dict(name=f"secondary vertical frame{frame}", U=0, L=frame,
                                    pU=(sigma * u1, s * s3, -v4), pL=(0.0, s * s3, v1 + v2), axis=Z,
                                    k=self.k5, D=self.D1, vector=False, preload=self.P_s))
                # yaw spring k6 + damper D6 along x
                rows[s].append(dict(name=f"yaw frame{frame}", U=0, L=frame,
                                    pU=(sigma * (u1 + s4), s * (a + l1 + l2 + l3 / 2), -h2),
                                    pL=(0.0, s * (a + l1 + l2 + l3 / 2), 0.0), axis=X, k=self.k6,
                                    D=self.D6, vector=False, preload=0.0))
            for w in range(4):
                frame, tau = self.ws_frame[w], self.ws_tau[w]
                # primary lateral spring k1 + vector damper D5, frame (U) – wheelset (L)
                rows[s].append(dict(name=f"primary lateral wheelset{w + 1}", U=frame, L=3 + w,
                                    pU=(tau * u2, s * (aw + l1), -h1), pL=(0.0, s * aw, 0.0), axis=Y,
                                    k=self.k1, D=self.D5, vector=True, preload=0.0))
                # primary vertical spring k3 + vector damper D4, preload P_p
                rows[s].append(dict(name=f"primary vertical wheelset{w + 1}", U=frame, L=3 + w,
                                    pU=(tau * u2, s * s1, v1), pL=(0.0, s * s1, 0.0), axis=Z,
                                    k=self.k3, D=self.D4, vector=True, preload=self.P_p))
                # primary longitudinal spring k2 + vector damper D3
                rows[s].append(dict(name=f"primary longitudinal wheelset{w + 1}", U=frame, L=3 + w,
                                    pU=(tau * x1, s * s1, -h1), pL=(0.0, s * s1, 0.0), axis=X,
                                    k=self.k2, D=self.D3, vector=True, preload=0.0))
        links = rows[+1] + rows[-1]
        self.n_pairs = len(rows[+1])
        self.link_names = [("left " if i < self.n_pairs else "right ") + l["name"] for i, l in enumerate(links)]
        self.link_U = np.array([l["U"] for l in links])
        self.link_L = np.array([l["L"] for l in links])
        self.link_pU = np.array([l["pU"] for l in links], dtype=float)
        self.link_pL = np.array([l["pL"] for l in links], dtype=float)
        self.link_axis = np.array([l["axis"] for l in links])
        self.link_k = np.array([l["k"] for l in links])
        self.link_D = np.array([l["D"] for l in links])
        self.link_vector = np.array([l["vector"] for l in links])
        self.link_preload = np.array([l["preload"] for l in links])
        # §2: rest vector U − L from the nominal points; Link::connect
        self.link_cU = self.cog[self.link_U]
        self.link_cL = self.cog[self.link_L]
        self.link_rest_nominal = (self.link_cU + self.link_pU) - (self.link_cL + self.link_pL)
        # §2 end: its z lengthened by the static deflection P/k (Link::correctForStaticLoads)
        rest = self.link_rest_nominal.copy()
        rest[:, 2] += self.link_preload / self.link_k * (self.link_axis == 2)
        self.link_rest = rest
        self._rows = np.arange(len(links))

    # ------------------------------------------------------------------------------------------
    # The RSGEO table (tests/data/cooperrider/README.md)
    # ------------------------------------------------------------------------------------------
    def _read_table(self, path):
        """Read the table as DYTSI's RSGEOTableReader does and build the natural cubic splines."""
        lines = Path(path).read_text().splitlines()
        start = next(i for i, line in enumerate(lines) if line.startswith("#"))
        rows = []
        for line in lines[start + 2:]:          # line start+1 holds the 13 column names
            if line.startswith("#"):
                break
            if line.strip():
                rows.append([float(v) for v in line.split()])
        self.table = np.array(rows)
        if self.table.ndim != 2 or self.table.shape[1] != 13:
            raise ValueError(f"{path}: expected 13 columns, got shape {self.table.shape}")
        eta = self.table[:, 0]
        #: MODEL.md §3 / §8.14: derailment limit = |first η|
        self.max_displacement = abs(eta[0])
        # README: every column 1–12 is a GSL cspline in η (natural: y'' = 0 at both ends)
        self.splines = {j: CubicSpline(eta, self.table[:, j], bc_type="natural") for j in range(1, 13)}
        # The same twelve piecewise polynomials side by side, so one call looks up all columns
        # (PPoly evaluates each column with the same arithmetic as its own spline).
        self._lookup = PPoly(np.stack([self.splines[j].c for j in range(1, 13)], axis=-1), eta)
        #: r̄0 = r(η = 0) [m], computed once (MODEL.md §3, §8.7)
        self.r_bar0 = float(self.splines[6](0.0))

    def lookup(self, eta):
        """Table columns 1–12 at η [m]: array (..., 12), column j at index j − 1."""
        return self._lookup(eta)

    # ------------------------------------------------------------------------------------------
    # MODEL.md §0/§2: body kinematics and link forces
    # ------------------------------------------------------------------------------------------
    @staticmethod
    def _kinematics(x):
        """(0, y, z), θ = (φ, χ, ψ) and their rates for the 7 bodies; wheelsets have χ = 0 (§0)."""
        q = np.zeros((7, 3))
        qd = np.zeros((7, 3))
        th = np.zeros((7, 3))
        thd = np.zeros((7, 3))
        for b in range(3):                       # car body, frames: y ẏ z ż φ φ̇ χ χ̇ ψ ψ̇
            o = 10 * b
            q[b, 1], qd[b, 1], q[b, 2], qd[b, 2] = x[o], x[o + 1], x[o + 2], x[o + 3]
            th[b, 0], thd[b, 0], th[b, 1], thd[b, 1] = x[o + 4], x[o + 5], x[o + 6], x[o + 7]
            th[b, 2], thd[b, 2] = x[o + 8], x[o + 9]
        for w in range(4):                       # wheelsets: y ẏ z ż φ φ̇ β ψ ψ̇ (β turns no point)
            o, b = 30 + 9 * w, 3 + w
            q[b, 1], qd[b, 1], q[b, 2], qd[b, 2] = x[o], x[o + 1], x[o + 2], x[o + 3]
            th[b, 0], thd[b, 0] = x[o + 4], x[o + 5]
            th[b, 2], thd[b, 2] = x[o + 7], x[o + 8]
        return q, qd, th, thd

    @staticmethod
    def _cross(a, b):
        """a × b row by row, arrays (n, 3)."""
        return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
                         a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                         a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)

    @staticmethod
    def _body_axes(theta, F):
        """F − θ × F = (F_x − χF_z + ψF_y, F_y − ψF_x + φF_z, F_z − φF_y + χF_x), MODEL.md §2."""
        phi, chi, psi = theta[:, 0], theta[:, 1], theta[:, 2]
        return np.stack([F[:, 0] - chi * F[:, 2] + psi * F[:, 1],
                         F[:, 1] - psi * F[:, 0] + phi * F[:, 2],
                         F[:, 2] - phi * F[:, 1] + chi * F[:, 0]], axis=1)

    def link_forces(self, x):
        """Force on the lower body and the moments on both bodies of every link (MODEL.md §2).

        Parameters
        ----------
        x : array_like, shape (66,)
            State [m, rad, m/s, rad/s].

        Returns
        -------
        F_L, M_L, F_U, M_U : ndarray, shape (36, 3)
            Track-frame force on the lower / upper body [N] and body-axis moment about its CoM
            [N m], per link (the spring and the damper on the same points together: 36 springs and
            36 dampers), the 18 left links first, then the 18 right ones in the same order.
        """
        q, qd, th, thd = self._kinematics(x)
        U, L, pU, pL = self.link_U, self.link_L, self.link_pU, self.link_pL
        # §0: P = c + (0, y, z) + p + θ × p,  Ṗ = (0, ẏ, ż) + θ̇ × p
        P_U = (self.link_cU + q[U]) + (pU + self._cross(th[U], pU))
        P_L = (self.link_cL + q[L]) + (pL + self._cross(th[L], pL))
        Pd_U = qd[U] + self._cross(thd[U], pU)
        Pd_L = qd[L] + self._cross(thd[L], pL)
        length = P_U - P_L                     # L = P_U − P_L
        speed = Pd_U - Pd_L                    # Ṗ_U − Ṗ_L
        rows, e = self._rows, self.link_axis
        L_e = length[rows, e]
        L0_e = self.link_rest[rows, e]
        # §2 spring along e: F_L = k(|L_e| − |L0_e|) sgn(L0_e) ê  (the preload sits in L0_e)
        f_e = self.link_k * (np.abs(L_e) - np.abs(L0_e)) * np.sign(L0_e)
        # §2 damper along e (secondary): F_L = D (Ṗ_U − Ṗ_L)_e ê
        f_e = f_e + np.where(self.link_vector, 0.0, self.link_D * speed[rows, e])
        F_L = np.zeros_like(length)
        F_L[rows, e] = f_e
        # §2 vector damper (primary): F_L = D [(Ṗ_U − Ṗ_L)·n] n, n = L/|L|
        norm = np.sqrt(length[:, 0] ** 2 + length[:, 1] ** 2 + length[:, 2] ** 2)
        n = length / norm[:, None]
        v_n = speed[:, 0] * n[:, 0] + speed[:, 1] * n[:, 1] + speed[:, 2] * n[:, 2]
        F_L = F_L + np.where(self.link_vector, self.link_D * v_n, 0.0)[:, None] * n
        F_U = -F_L                              # §2: F_U = −F_L
        # §2 moment: M_B = p_B × (F_B − θ_B × F_B)
        M_L = self._cross(pL, self._body_axes(th[L], F_L))
        M_U = self._cross(pU, self._body_axes(th[U], F_U))
        return F_L, M_L, F_U, M_U

    def suspension_loads(self, x):
        """ΣF [N] (track frame) and ΣM [N m] (body axes) of the links on each of the 7 bodies."""
        F_L, M_L, F_U, M_U = self.link_forces(x)
        n = self.n_pairs
        F = np.zeros((7, 3))
        M = np.zeros((7, 3))
        # left + right of each pair first, then the pairs in a fixed order (exact mirror symmetry)
        np.add.at(F, self.link_L[:n], F_L[:n] + F_L[n:])
        np.add.at(M, self.link_L[:n], M_L[:n] + M_L[n:])
        np.add.at(F, self.link_U[:n], F_U[:n] + F_U[n:])
        np.add.at(M, self.link_U[:n], M_U[:n] + M_U[n:])
        return F, M

    # ------------------------------------------------------------------------------------------
    # MODEL.md §3–§5: contact of one wheelset
    # ------------------------------------------------------------------------------------------
    def wheelset_contact(self, x, v, w, rows=None):
        """Contact quantities of wheelset ``w`` (0–3) at state ``x`` and speed ``v``.

        Parameters
        ----------
        x : array_like, shape (66,)
            State [m, rad, m/s, rad/s].
        v : float
            Forward speed [m/s].
        w : int
            Wheelset index 0–3 (wheelset1 … wheelset4).
        rows : tuple of ndarray, optional
            The table rows at η_L = y and η_R = −y (from :meth:`lookup`), if already looked up.

        Returns
        -------
        dict
            Per wheel ``"L"`` and ``"R"`` a dict with the table values, y_r, dq [m], N [N], a, b [m],
            ξx, ξy [-], ξs [1/m], F_cx, F_cy [N], F_x, F_y, F_z, N_y, N_z, Y, Z [N], T_phi, T_chi,
            T_psi [N m] and ``active`` (whether the wheel contributes); forces and torques are 0 for a
            wheel that does not.

        Raises
        ------
        Derailment
            If |y| > 0.017 m (MODEL.md §3).
        FloatingPointError
            If the linear creep force is exactly 0 (0/0 in the saturation, MODEL.md §5).
        """
        o = 30 + 9 * w
        y, yd, z, zd, phi, phid, beta, psi, psid = (float(x[o + i]) for i in range(9))
        if abs(y) > self.max_displacement:
            raise Derailment(f"wheelset{w + 1}: derailment, |y| = {abs(y):.6g} m > {self.max_displacement:g} m")
        if rows is None:
            rows = self.lookup(np.array([y, -y]))
        tau = self.ws_tau[w]
        R, phi_se = self.radius, self.cant
        b_curve = self.u2
        a_ws = self.a_ws
        # §4: ψ̃ = ψ + τ b/R;  Ω = v/r̄0 + β
        psi_t = psi + tau * b_curve / R
        Omega = v / self.r_bar0 + beta
        out = {}
        for side, row in (("L", rows[0]), ("R", rows[1])):
            N0, delta, a0, b0, aw, rw, C11, C22, C23, _z_rail, q0, _y_rail = (float(c) for c in row)
            # §3: η_L = y, φ_L = φ;  η_R = −y, φ_R = −φ
            eta, phi_w = (y, phi) if side == "L" else (-y, -phi)
            d = dict(eta=eta, N0=N0, delta=delta, a0=a0, b0=b0, a_w=aw, r_w=rw, C11=C11, C22=C22,
                     C23=C23, q0=q0, y_r=_y_rail, dq=0.0, N=N0, a=a0, b=b0, xi_x=0.0, xi_y=0.0,
                     xi_s=0.0, F_cx=0.0, F_cy=0.0, F_x=0.0, F_y=0.0, F_z=0.0, N_y=0.0, N_z=0.0,
                     Y=0.0, Z=0.0, T_phi=0.0, T_chi=0.0, T_psi=0.0, active=False)
            out[side] = d
            if not N0 > self.min_normal:       # §3: y_r, dq, N only for a wheel with N0 > 1 N
                continue
            # §3: rail-side contact coordinate (overwrites column 12)
            y_r = (rw - aw * math.tan(phi_w)) * math.sin(phi_w) + aw / math.cos(phi_w) + eta
            # §3: penetration change, as coded
            if side == "L":
                dq = -(y_r - y - aw - phi * rw) * math.sin(delta + phi) - (z + phi * aw) * math.cos(delta + phi)
            else:
                dq = (-y_r - y + aw - phi * rw) * math.sin(delta - phi) - (z - phi * aw) * math.cos(delta - phi)
            # §3: N = N0 (1 + dq/q0)^1.5; pow of a negative base is NaN in C, and N is then 0 (lift-off)
            base = 1 + dq / q0
            N = N0 * base ** 1.5 if base >= 0 else 0.0
            # §3: semi-axes scaled by (N/N0)^(1/3); the C_ij stay
            N3 = (N / N0) ** (1.0 / 3.0)
            a_c, b_c = a0 * N3, b0 * N3
            d.update(y_r=y_r, dq=dq, N=N, a=a_c, b=b_c)
            if not N > self.min_normal:        # §3: and then the updated N > 1 N
                continue
            # §4: creepages
            if side == "L":
                xi_x = (v + psi_t * yd + rw * (psi_t * phid - Omega) - aw * psid
                        + a_ws * v * math.cos(phi_se) / R) / v
                xi_y = ((-v * psi_t * (1 + a_ws * math.cos(phi_se) / R) + phi * zd + yd + rw * phid)
                        * math.cos(delta) + (-phi * yd + zd + aw * phid) * math.sin(delta)) / v
                xi_s = (-(Omega - psi_t * phid) * math.sin(delta) + psid * math.cos(delta)) / v
            else:
                xi_x = (v + psi_t * yd + rw * (psi_t * phid - Omega) + aw * psid
                        - a_ws * v * math.cos(phi_se) / R) / v
                xi_y = ((-v * psi_t * (1 - a_ws * math.cos(phi_se) / R) + phi * zd + yd + rw * phid)
                        * math.cos(delta) - (-phi * yd + zd - aw * phid) * math.sin(delta)) / v
                xi_s = ((Omega - psi_t * phid) * math.sin(delta) + psid * math.cos(delta)) / v
            # §5: linear Kalker, F_x⁰ = −G a b C11 ξx, F_y⁰ = −G a b (C22 ξy + √(ab) C23 ξs)
            Fx0 = -a_c * b_c * self.G * C11 * xi_x
            Fy0 = -a_c * b_c * self.G * (C22 * xi_y + math.sqrt(a_c * b_c) * C23 * xi_s)
            # §5: saturation of the resultant (Johnson–Vermeulen cubic), no spin moment
            F0 = math.sqrt(Fx0 ** 2 + Fy0 ** 2)
            if F0 == 0.0:
                raise FloatingPointError(f"wheelset{w + 1} {side}: linear creep force exactly 0 (0/0, MODEL.md §5)")
            u = F0 / (self.mu * N)
            F = self.mu * N * (u - u ** 2 / 3 + u ** 3 / 27) if u < 3 else self.mu * N
            eps = F / F0
            F_cx, F_cy = eps * Fx0, eps * Fy0
            # §3: force components on the wheelset, torques about its CoM (no r·Y roll term, §8.5)
            if side == "L":
                F_x = F_cx - F_cy * psi * math.cos(delta)
                F_y = F_cx * psi + F_cy * math.cos(delta + phi)
                F_z = F_cy * math.sin(delta + phi)
                N_y = -N * math.sin(delta + phi)
                N_z = N * math.cos(delta + phi)
                Y, Z = F_y + N_y, F_z + N_z
                T_phi = aw * (Z - phi * Y)
                T_chi = -rw * (F_x + psi * Y)
                T_psi = -aw * (F_x + psi * Y)
            else:
                F_x = F_cx - F_cy * psi * math.cos(delta)
                F_y = F_cx * psi + F_cy * math.cos(delta - phi)
                F_z = -F_cy * math.sin(delta - phi)
                N_y = N * math.sin(delta - phi)
                N_z = N * math.cos(delta - phi)
                Y, Z = F_y + N_y, F_z + N_z
                T_phi = -aw * (Z - phi * Y)
                T_chi = -rw * (F_x + psi * Y)
                T_psi = aw * (F_x + psi * Y)
            d.update(xi_x=xi_x, xi_y=xi_y, xi_s=xi_s, F_cx=F_cx, F_cy=F_cy, F_x=F_x, F_y=F_y, F_z=F_z,
                     N_y=N_y, N_z=N_z, Y=Y, Z=Z, T_phi=T_phi, T_chi=T_chi, T_psi=T_psi, active=True)
        return out

    # ------------------------------------------------------------------------------------------
    # MODEL.md §6: equations of motion
    # ------------------------------------------------------------------------------------------
    def rhs(self, x, v):
        """dx/dt of the 66 states at speed ``v`` (MODEL.md §6).

        Parameters
        ----------
        x : array_like, shape (66,)
            State in DYTSI order [m, rad, m/s, rad/s] (:data:`STATE_NAMES`).
        v : float
            Forward speed [m/s].

        Returns
        -------
        ndarray, shape (66,)
            Time derivative of the state.

        Raises
        ------
        Derailment
            If a wheelset has |y| > 0.017 m.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != (66,):
            raise ValueError(f"state must have 66 entries, got shape {x.shape}")
        F, M = self.suspension_loads(x)
        R, phi_se, g = self.radius, self.cant, self.g
        dx = np.empty(66)

        # §6 car body and frames: m ÿ = ΣF_y + F_g,y + F_c,y; m z̈ = ΣF_z + F_g,z + F_c,z;
        # Ix φ̈ = ΣM_x; Ix χ̈ = ΣM_y (Ix, not Iy: §8.2); Iz ψ̈ = ΣM_z
        inertia = ((self.m_car, self.Ix_car, self.Iz_car),
                   (self.m_frame, self.Ix_frame, self.Iz_frame),
                   (self.m_frame, self.Ix_frame, self.Iz_frame))
        for b, (m, Ix, Iz) in enumerate(inertia):
            o = 10 * b
            Fg_y, Fg_z = -m * g * math.sin(phi_se), -m * g * math.cos(phi_se)
            Fc_y, Fc_z = m * math.cos(phi_se) * v ** 2 / R, -m * math.sin(phi_se) * v ** 2 / R
            dx[o] = x[o + 1]
            dx[o + 1] = (F[b, 1] + Fg_y + Fc_y) / m
            dx[o + 2] = x[o + 3]
            dx[o + 3] = (F[b, 2] + Fg_z + Fc_z) / m
            dx[o + 4] = x[o + 5]
            dx[o + 5] = M[b, 0] / Ix
            dx[o + 6] = x[o + 7]
            dx[o + 7] = M[b, 1] / Ix
            dx[o + 8] = x[o + 9]
            dx[o + 9] = M[b, 2] / Iz

        # §6 wheelsets
        m, Ix, Iy, Iz = self.m_ws, self.Ix_ws, self.Iy_ws, self.Iz_ws
        eta = np.empty(8)
        eta[0::2] = x[30::9][:4]
        eta[1::2] = -x[30::9][:4]
        table_rows = self.lookup(eta)            # §3: η_L = y, η_R = −y (|y| checked in wheelset_contact)
        for w in range(4):
            o, b = 30 + 9 * w, 3 + w
            c = self.wheelset_contact(x, v, w, rows=(table_rows[2 * w], table_rows[2 * w + 1]))
            cl, cr = c["L"], c["R"]
            phid, beta, psid = x[o + 5], x[o + 6], x[o + 8]
            Omega = v / self.r_bar0 + beta
            Fg_y, Fg_z = -m * g * math.sin(phi_se), -m * g * math.cos(phi_se)
            Fc_y, Fc_z = m * math.cos(phi_se) * v ** 2 / R, -m * math.sin(phi_se) * v ** 2 / R
            # §6: G_φ = (Iy − Iz)Ωψ̇ − [Ix + (Iy − Iz)]Ω cos φ_se v/R,  G_ψ = (Ix − Iy)Ωφ̇  (§8.4)
            G_phi = (Iy - Iz) * Omega * psid - (Ix + (Iy - Iz)) * Omega * math.cos(phi_se) * v / R
            G_psi = (Ix - Iy) * Omega * phid
            dx[o] = x[o + 1]
            dx[o + 1] = (F[b, 1] + (cl["Y"] + cr["Y"]) + Fg_y + Fc_y) / m
            dx[o + 2] = x[o + 3]
            dx[o + 3] = (F[b, 2] + (cl["Z"] + cr["Z"]) + Fg_z + Fc_z) / m
            dx[o + 4] = x[o + 5]
            dx[o + 5] = (M[b, 0] + (cl["T_phi"] + cr["T_phi"]) + G_phi) / Ix
            dx[o + 6] = (cl["T_chi"] + cr["T_chi"]) / Iy           # Iy β̇ = T_χ,L + T_χ,R
            dx[o + 7] = x[o + 8]
            dx[o + 8] = (M[b, 2] + (cl["T_psi"] + cr["T_psi"]) + G_psi) / Iz
        return dx

    # ------------------------------------------------------------------------------------------
    # Linearisation and the linear critical speed
    # ------------------------------------------------------------------------------------------
    def jacobian(self, x, v, h=1e-7):
        """∂f/∂x by central differences with step ``h`` on every state (MODEL.md §6 end: DYTSI's 1e-7).

        Parameters
        ----------
        x : array_like, shape (66,)
            State [m, rad, m/s, rad/s].
        v : float
            Forward speed [m/s].
        h : float
            Step on each state [its unit].

        Returns
        -------
        ndarray, shape (66, 66)
        """
        x = np.asarray(x, dtype=float)
        J = np.empty((66, 66))
        for j in range(66):
            xp, xm = x.copy(), x.copy()
            xp[j] += h
            xm[j] -= h
            J[:, j] = (self.rhs(xp, v) - self.rhs(xm, v)) / (2 * h)
        return J

    #: the symmetric static unknowns: z and χ of car and frames, z and β of the wheelsets
    _STATIC = [_INDEX[f"{b}_{c}"] for b in BODIES[:3] for c in ("z", "pitch")] + \
              [_INDEX[f"{b}_{c}"] for b in BODIES[3:] for c in ("z", "spin_rate")]

    def static_state(self, v, tol=1e-10, max_iter=20):
        """The centred static equilibrium at speed ``v`` (all lateral, roll, yaw states and rates 0).

        The all-zero state is not one: the wheelsets' normal forces exceed their loads by about
        104 N plus the vertical part of the spin creep force (MODEL.md §8.11). Newton's method on the
        symmetric unknowns (z, χ of car and frames; z, β of the wheelsets) against their
        accelerations (ż̈, χ̈, β̇) settles it; the mirror symmetry keeps the rest at exactly 0.

        Parameters
        ----------
        v : float
            Forward speed [m/s].
        tol : float
            Convergence: largest |acceleration| [m/s², rad/s²].
        max_iter : int
            Newton iterations at most.

        Returns
        -------
        ndarray, shape (66,)
        """
        idx = np.array(self._STATIC)
        # the acceleration rows: the derivative of the rate state next to each unknown; β is its own
        acc = np.array([i if STATE_NAMES[i].endswith("spin_rate") else i + 1 for i in idx])
        x = np.zeros(66)
        for _ in range(max_iter):
            r = self.rhs(x, v)[acc]
            if np.max(np.abs(r)) < tol:
                return x
            h = 1e-9
            J = np.empty((len(idx), len(idx)))
            for k, i in enumerate(idx):
                xp, xm = x.copy(), x.copy()
                xp[i] += h
                xm[i] -= h
                J[:, k] = (self.rhs(xp, v)[acc] - self.rhs(xm, v)[acc]) / (2 * h)
            x[idx] -= np.linalg.solve(J, r)
        raise RuntimeError(f"static state at v = {v} m/s: no convergence, max residual "
                           f"{np.max(np.abs(self.rhs(x, v)[acc])):.3g}")

    def eigenvalues(self, v, at="static", block="lateral"):
        """Eigenvalues and eigenvectors of the Jacobian at the centred state.

        At a mirror-symmetric state the Jacobian of this mirror-symmetric model splits exactly into a
        lateral block (the states :func:`mirror` negates: y, φ, ψ and their rates, 42 states) and a
        vertical block (z, χ, β and rates, 24 states); the central differences keep the split
        exact, as the two perturbed states are each other's mirror. Hunting lives in the lateral
        block. The vertical block holds an almost undamped frame-pitch mode (7.93 Hz, the primary
        suspension has no damping, MODEL.md §8.9) whose real part, about −8e-6/v [1/s], is of the
        order of the differencing error, so it is kept out of the search for the hunting mode.

        Parameters
        ----------
        v : float
            Forward speed [m/s].
        at : {"static", "zero"}
            Linearise at :meth:`static_state` or at the all-zero state.
        block : {"lateral", "vertical", "all"}
            Which states.

        Returns
        -------
        lam : ndarray
            Eigenvalues [1/s].
        vec : ndarray, shape (66, len(lam))
            Eigenvectors in columns, as full 66-state vectors (0 outside the block).
        """
        x = self.static_state(v) if at == "static" else np.zeros(66)
        J = self.jacobian(x, v)
        states = {"lateral": _ODD_MASK, "vertical": ~_ODD_MASK, "all": np.ones(66, bool)}[block]
        lam, sub = np.linalg.eig(J[np.ix_(states, states)])
        vec = np.zeros((66, len(lam)), dtype=complex)
        vec[states] = sub
        return lam, vec

    def linear_critical_speed(self, v_lo, v_hi, tol=0.01, at="static"):
        """The speed where the largest real part of the lateral eigenvalues crosses 0, by bisection.

        Parameters
        ----------
        v_lo, v_hi : float
            Bracket [m/s]: stable at ``v_lo``, unstable at ``v_hi``.
        tol : float
            Width of the final bracket [m/s].
        at : {"static", "zero"}
            Linearisation point (:meth:`eigenvalues`).

        Returns
        -------
        CriticalSpeed
            The speed (midpoint of the final bracket), the frequency |Im λ|/2π of the critical
            eigenvalue there, and the lateral amplitudes |y| of each body in its eigenvector (the
            body with the largest is ``dominant_body``).
        """
        def growth(v):
            lam, vec = self.eigenvalues(v, at=at, block="lateral")
            k = int(np.argmax(lam.real))
            return lam[k], vec[:, k]

        g_lo, g_hi = growth(v_lo)[0].real, growth(v_hi)[0].real
        if not (g_lo < 0 < g_hi):
            raise ValueError(f"no crossing in [{v_lo}, {v_hi}] m/s: max Re λ = {g_lo:.4g}, {g_hi:.4g} 1/s")
        lo, hi = float(v_lo), float(v_hi)
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            if growth(mid)[0].real < 0:
                lo = mid
            else:
                hi = mid
        vc = 0.5 * (lo + hi)
        lam, vec = growth(vc)
        lat = {b: abs(vec[OFFSET[b]]) for b in BODIES}
        yaw_i = {b: OFFSET[b] + (7 if b.startswith("wheelset") else 8) for b in BODIES}
        yaw = {b: abs(vec[yaw_i[b]]) for b in BODIES}
        scale = max(lat.values())
        return CriticalSpeed(speed=vc, frequency=abs(lam.imag) / (2 * math.pi), eigenvalue=complex(lam),
                             dominant_body=max(lat, key=lat.get),
                             lateral_amplitudes={b: a / scale for b, a in lat.items()},
                             yaw_amplitudes={b: a / scale for b, a in yaw.items()}, bracket=(lo, hi))
