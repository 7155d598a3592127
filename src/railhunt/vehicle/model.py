"""An assembled vehicle as an object of the Python API: :class:`VehicleModel`.

It holds the arrays of :mod:`railhunt.vehicle.assembly`, the names and units of every state and
output, and evaluates the compiled right-hand side (or the same code as plain Python) at any
state and speed; it finds the static equilibrium. Every study takes such a model.
"""
from __future__ import annotations

import numpy as np

from railhunt.errors import RailhuntInputError
from railhunt.track import table as track_tables
from railhunt.vehicle import kernel as K
from railhunt.vehicle import wheel_contact as W
from railhunt.vehicle.assembly import assemble
from railhunt.vehicle.description import VehicleDescription, load_description

#: Indices in :meth:`VehicleModel.args` of the arrays the kernel writes (p, aux, work, ref).
WRITTEN_ARGS = (0, 6, 7, 8)


class VehicleModel:
    """A vehicle assembled from its description, ready for the compiled kernel.

    Parameters
    ----------
    vehicle : str, Path or VehicleDescription
        A built-in vehicle name (``railhunt.vehicle.description.builtin_vehicles()``), a
        description file, or a description already loaded. Default: the empty Y25 wagon.
    parameters : dict, optional
        Parameter values over the description's (nested, SI).
    creep, friction : bool
        Switch the creep forces and all dry friction off (for energy and linear checks).
    cache : bool
        Reuse contact tables computed before (on disk).
    """

    def __init__(self, vehicle="y25_empty", *, parameters=None, creep=True, friction=True, cache=True):
        if isinstance(vehicle, VehicleDescription):
            desc = vehicle
        else:
            desc = load_description(vehicle, parameters=parameters)
        self._build(desc, creep, friction, cache)

    def _build(self, desc, creep, friction, cache):
        self.description = desc
        self.creep = creep
        self.friction = friction
        a = self.assembly = assemble(desc, creep=creep, friction=friction, cache=cache)
        self.p = a.g                   # global reals; p[K.P_FRICTION_MODE] is switched by the solvers
        self.aux = np.zeros(len(a.aux_names))
        self.work = np.zeros(K.work_size(a.iw.shape[0], a.bb.shape[0], a.blk.shape[0]))
        self.ref = np.zeros((5, max(int(a.g[K.G_NK]), a.ji.shape[0], 1)))
        self.track = track_tables.straight_table()   # the kernel's track table (railhunt.track.table)
        self._equilibria = {}          # static_equilibrium's solutions by (digest, speed, tol, start)

    def set_flexible_track(self, flexible_track):
        """Put the vehicle on a flexible track (rail masses on springs and dampers under every wheel,
        docs/track.md) or back on a rigid one (None): re-assembles the vehicle with the rails' states.

        ``flexible_track``: a :class:`railhunt.track.flexible.FlexibleTrack`, its table (dict), or
        ``"default"`` / ``"rigid"``.
        """
        import dataclasses

        from railhunt.track.flexible import FlexibleTrack, read_flexible_track

        ft = flexible_track
        if ft is not None and not isinstance(ft, FlexibleTrack):
            ft = read_flexible_track(ft, "flexible track")
        if ft is not None and not ft.supports:
            ft = None
        track = self.track
        self._build(dataclasses.replace(self.description, flexible_track=ft), self.creep, self.friction, cache=True)
        self.track = track
        return self

    def thread_copy(self):
        """The same vehicle with scratch of its own, for a study running in another thread: the
        kernel writes into ``p`` (the friction mode), ``aux``, ``work`` and ``ref``, so two threads
        on one model would mix their runs. The assembly's constant tables are shared."""
        import copy

        twin = copy.copy(self)
        twin.p = self.p.copy()
        twin.aux, twin.work, twin.ref = self.aux.copy(), self.work.copy(), self.ref.copy()
        twin.track = self.track.copy()
        return twin

    def reset_scratch(self) -> None:
        """Zero the kernel's scratch arrays (friction references, work space, auxiliary outputs) in
        place, as a freshly built model has them; the arrays handed to the kernel stay the same."""
        self.aux[:] = 0.0
        self.work[:] = 0.0
        self.ref[:] = 0.0

    # -- names -------------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.description.name

    @property
    def n_state(self) -> int:
        return self.assembly.n_state

    def state_table(self):
        """(name, unit, description) of every state, in state order."""
        return list(self.assembly.states)

    def state_kinds(self) -> np.ndarray:
        """Kind of every state: 0 a coordinate, 1 a rate, 2 a first-order state."""
        return self.assembly.kinds.copy()

    def index(self, name: str) -> int:
        """Index of the state called ``name``."""
        for k, row in enumerate(self.assembly.states):
            if row[0] == name:
                return k
        raise RailhuntInputError(f"{self.name} has no state {name!r}")

    def aux_index(self, name: str) -> int:
        """Index of the auxiliary output called ``name``."""
        for k, (n, _) in enumerate(self.assembly.aux_names):
            if n == name:
                return k
        raise RailhuntInputError(f"{self.name} has no output {name!r}")

    @property
    def n_wheelsets(self) -> int:
        return self.assembly.iw.shape[0]

    def table_position(self, y, i: int = 0):
        """Interval index and fraction of y [m] on wheelset ``i``'s contact table."""
        rw = self.assembly.rw[i]
        return W.table_position.py_func(y, rw[K.RW_Y0], rw[K.RW_DY], int(rw[K.RW_N]))

    def table_step(self, i: int = 0) -> float:
        """Grid step [m] of wheelset ``i``'s contact table."""
        return float(self.assembly.rw[i, K.RW_DY])

    def rolling_radius(self, i: int = 0) -> float:
        """Nominal rolling radius r0 [m] of wheelset ``i`` (the table's at y = 0): Ω0 = V/r0."""
        return float(self.assembly.rw[i, K.RW_RC0])

    def derailment_limit(self, i: int = 0) -> float:
        """|y| [m] beyond which wheelset ``i`` leaves its contact table."""
        return float(self.assembly.rw[i, K.RW_YLIM])

    # -- evaluation --------------------------------------------------------------------------------
    def args(self, speed_t, speed_v, track=None):
        """The kernel's ``args`` tuple for a speed profile (knots [s], [m/s]) on the model's track
        (:meth:`set_track`) or on ``track`` (a track table, railhunt.track.table)."""
        a = self.assembly
        trk = self.track if track is None else np.ascontiguousarray(track, dtype=float)
        return (self.p, a.tab, np.ascontiguousarray(speed_t, dtype=float), np.ascontiguousarray(speed_v, dtype=float),
                a.minv, a.tsv, self.aux, self.work, self.ref, a.iw, a.rw, a.bb, a.blk, a.ie, a.re, a.jr, a.ji,
                a.qpairs, a.tsp, trk, a.bpos, a.bref)

    def set_track(self, track=None, *, curve_radius=None, cant=0.0, s_first=None, s_last=None, ds=0.5, rails=None):
        """Put the model on a track: every later ``rhs``, ``args`` and study runs on it.

        Parameters
        ----------
        track : Track or ndarray, optional
            A :class:`railhunt.track.Track` (sampled from ``s_first`` to ``s_last`` [m] at ``ds`` [m],
            default its start minus the vehicle's length to 2 km past it) or a track table already
            sampled (railhunt.track.table). None with no ``curve_radius``: straight track.
        curve_radius : float, optional
            Radius [m] of a curve without end (> 0 right-hand, inf straight).
        cant : float
            Its cant angle [rad] (raising the outer rail).
        rails : dict, optional
            Rail displacements [m] on the sampled grid (railhunt.track.table.RAIL_CHANNELS).
        """
        self.track = self.track_table(track, curve_radius=curve_radius, cant=cant, s_first=s_first, s_last=s_last,
                                      ds=ds, rails=rails)
        return self

    def track_table(self, track=None, *, curve_radius=None, cant=0.0, s_first=None, s_last=None, ds=0.5, rails=None):
        """The kernel's track table for a track, a curve or straight track (see :meth:`set_track`)."""
        if track is not None and curve_radius is not None:
            raise RailhuntInputError("give a track or a curve radius, not both")
        if curve_radius is not None:
            return track_tables.curve_table(float(curve_radius), float(cant))
        if track is None:
            return track_tables.curve_table(np.inf, float(cant)) if cant else track_tables.straight_table()
        if isinstance(track, np.ndarray):
            return np.ascontiguousarray(track, dtype=float)
        xs = self.assembly.bpos[:, 0]
        lo = min(0.0, track.start + float(xs.min()) - 10.0) if s_first is None else s_first
        hi = max(track.length, track.start + 2000.0) + float(xs.max()) if s_last is None else s_last
        return track_tables.track_table(track, lo, hi, ds, rails=rails)

    def rhs(self, t, x, speed=25.0, compiled=True, *, curve_radius=None, cant=None, track=None):
        """dx/dt at one state for a constant speed [m/s] (compiled kernel or plain Python).

        On the model's track (:meth:`set_track`, straight by default), or for this call in a curve
        without end of radius ``curve_radius`` [m] (> 0 right-hand) and cant angle ``cant`` [rad], or
        on ``track`` (a Track or a track table).
        """
        dxdt = np.zeros(self.n_state)
        trk = None
        if curve_radius is not None or track is not None or cant is not None:
            trk = self.track_table(track, curve_radius=curve_radius, cant=0.0 if cant is None else cant)
        args = self.args([0.0], [speed], track=trk)
        self.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
        if compiled:
            K.vehicle_rhs(float(t), np.asarray(x, dtype=float), dxdt, args)
        else:
            python_kernel()(float(t), np.asarray(x, dtype=float), dxdt, *args)
        return dxdt

    def auxiliary(self, t, x, speed=25.0, **track):
        """The kernel's auxiliary outputs at one state (a copy of ``aux``); ``track`` as :meth:`rhs`."""
        self.rhs(t, x, speed, **track)
        return self.aux.copy()

    def zero_state(self) -> np.ndarray:
        """Centred vehicle at rest (elastic wheelsets at their rigid pose, not yet sunk in)."""
        return np.zeros(self.n_state)

    def place_wheelsets(self, x, dy) -> np.ndarray:
        """A copy of state ``x`` with every wheelset moved laterally by ``dy`` [m].

        Elastic formulation: each wheelset's vertical position and roll follow the rigid pose
        at its new y, keeping its sink into the rails (so the wheels neither lift nor dig in).
        """
        x = np.array(x, dtype=float)
        for i in range(self.n_wheelsets):
            x = self.place_wheelset(x, i, dy)
        return x

    def place_wheelset(self, x, i: int, dy) -> np.ndarray:
        """A copy of state ``x`` with wheelset ``i`` moved laterally by ``dy`` [m], its vertical
        position and roll following the rigid pose (elastic formulation; see :meth:`place_wheelsets`)."""
        x = np.array(x, dtype=float)
        a = self.assembly
        iw, rw = a.iw[i], a.rw[i]
        y_old = x[iw[K.IW_Y]]
        x[iw[K.IW_Y]] = y_old + dy
        if iw[K.IW_FORM] == W.ELASTIC:
            tb = a.tab[iw[K.IW_TAB]]
            for col, dcol, j in ((W.T_LIFT, W.T_DLIFT, K.IW_Z), (W.T_ROLL, W.T_DROLL, K.IW_ROLL)):
                pos = [W.table_position.py_func(yy, rw[K.RW_Y0], rw[K.RW_DY], int(rw[K.RW_N])) for yy in
                       (y_old, y_old + dy)]
                old, new = (W._hermite.py_func(tb, i_, s_, rw[K.RW_DY], col, dcol)[0] for i_, s_ in pos)
                x[iw[j]] += new - old
        return x

    def static_equilibrium(self, speed=10.0, tol=1e-9, start=None):
        """The centred vehicle settled under gravity and preloads (friction states K = 0).

        First the coordinates a symmetric vehicle moves (vertical positions, pitch of the
        bodies, wheelset x) with the steady spin rates; if the accelerations do not vanish then
        (an asymmetric vehicle), every position except the spin angles.

        ``start``: the equilibrium at another speed. On straight track the centred vehicle's
        creep forces vanish at every speed, so its equilibrium hardly depends on the speed (the
        spin states are deviations from V/r0): ``start`` is returned where its accelerations at
        ``speed`` pass the same test as a solution's, and polished from there otherwise (the
        eigenvalue scans solve one equilibrium instead of one per speed).

        On a curved track (:meth:`set_track`) the steady state in the curve: :meth:`steady_state`.
        """
        # a run asks for it more than once (its start, the step's sizing, the static wheel loads):
        # solved once per model state, speed and start (0.15 s each on the Y25)
        key = (self.digest(), float(speed), float(tol), None if start is None else np.asarray(start, float).tobytes())
        x = self._equilibria.get(key)
        if x is None:
            x = self._solve_static_equilibrium(speed, tol, start)
            if len(self._equilibria) >= 32:
                self._equilibria.clear()
            self._equilibria[key] = x.copy()
        return x.copy()

    def digest(self) -> str:
        """The vehicle as its kernel sees it: a hash of every array of :meth:`args` (assembly, global
        reals, track table) except those the kernel writes (:data:`WRITTEN_ARGS`), the global reals
        taken without the friction mode the integrators switch. The same for a model rebuilt from the
        same description; changed by any change in place."""
        from railhunt.solver.run_cache import array_digest

        a = self.args([0.0], [1.0])
        p = np.array(a[0], dtype=float)
        p[K.P_FRICTION_MODE] = 0.0
        return array_digest(p, *[a[i] for i in range(len(a)) if i not in WRITTEN_ARGS])

    def _solve_static_equilibrium(self, speed, tol, start):
        from scipy.optimize import least_squares

        if self.track[0, track_tables.TH_ACTIVE] > 0.5:
            return self.steady_state(speed, tol=max(tol, 1e-9))

        states = self.assembly.states
        kinds = self.assembly.kinds
        qpairs = self.assembly.qpairs
        rate_of = {int(q): int(r) for q, r in qpairs}
        spin = [int(self.assembly.iw[i, K.IW_SPIN]) for i in range(self.n_wheelsets)]
        pitch = {int(self.assembly.iw[i, K.IW_PITCH]) for i in range(self.n_wheelsets)}
        positions = [k for k in rate_of if k not in pitch]
        rails = {int(k) for k in self.assembly.iw[:, K.IW_RAIL:K.IW_RAIL + 4].ravel() if k >= 0}
        sym = [k for k in positions if states[k][0].endswith(("_z", "_pitch")) or k in rails or
               any(k == self.assembly.iw[i, K.IW_X] for i in range(self.n_wheelsets))]

        def residual(vals, idx):
            xx = x.copy()
            xx[idx] = vals[:len(idx)]
            xx[spin] = vals[len(idx):]
            d = self.rhs(0.0, xx, speed)
            return np.concatenate([d[[rate_of[k] for k in idx]], d[spin]])

        def solve(idx):
            v0 = np.concatenate([x[idx], x[spin]])
            sol = least_squares(residual, v0, args=(idx,), xtol=1e-15, ftol=1e-15, gtol=1e-15)
            x[idx] = sol.x[:len(idx)]
            x[spin] = sol.x[len(idx):]
            d = self.rhs(0.0, x, speed)
            return np.max(np.abs(d[kinds == 1]))

        # the given start as it is, if it passes; else each start polished: the given one, then the
        # rigid pose, then every vertical position pressed in by 10 µm (the Hertz law N ∝ δ^1.5 has
        # no stiffness at first touch, and from the rigid pose the solver can follow the
        # suspension's free vertical mode off the rails: a carbody on elastic wheelsets)
        lowered = [k for k in positions if states[k][0].endswith("_z")]
        starts = [] if start is None else [np.array(start, dtype=float)]
        for sink in (0.0, 1e-5):
            starts.append(self.zero_state())
            starts[-1][lowered] -= sink
        for j, x in enumerate(starts):
            worst = np.max(np.abs(self.rhs(0.0, x, speed)[kinds == 1])) if start is not None and j == 0 else np.inf
            if worst > tol:
                worst = solve(sym)
            if worst > tol:
                worst = solve(positions)
            if worst <= 1e3 * tol:
                return x
        raise RailhuntInputError(self._no_equilibrium(x, speed))

    def steady_unknowns(self):
        """Indices of the states a steady state solves for (every coordinate except the spin angles,
        the spin rates, the first-order states other than dry friction), of the residuals that must
        vanish there (their rates), and the number of dry-friction states (held at their values)."""
        a = self.assembly
        rate_of = {int(q): int(r) for q, r in a.qpairs}
        pitch = {int(a.iw[i, K.IW_PITCH]) for i in range(self.n_wheelsets)}
        positions = [k for k in rate_of if k not in pitch]
        k0, nk = int(a.g[K.G_K0]), int(a.g[K.G_NK])
        friction = set(range(k0, k0 + nk))
        first = [int(k) for k in np.flatnonzero(a.kinds == 2) if k not in friction]
        return positions + first, [rate_of[k] for k in positions] + first, nk

    def steady_state(self, speed=10.0, *, steps=4, tol=1e-9, x0=None, max_iter=40, friction="stuck"):
        """The vehicle at rest in its track's frame (a steady state in a curve; docs/equations.md §T6).

        From the static equilibrium on straight track, curvature, cant and rail displacements of the
        model's track table rise to their values in ``steps`` steps (halved, down to a 64th, where a
        step's solve fails, as a flange contact closes); at each a damped Newton
        iteration on this model's own right-hand side (central-difference Jacobian, least-squares
        step, halved until the largest residual falls) brings every acceleration below ``tol``.
        Dry friction (``friction``): "stuck" (default), every Kolsch element stuck at its straight-track
        equilibrium and deformed since with its stick stiffness, its force clipped at the slip limit
        (the split scheme's prediction, docs/equations.md §N2), the friction states then solved from
        that deformation by the scheme's implicit update and the positions polished with them held;
        "free", the friction states held at zero (the slip springs alone). A steady state with dry
        friction is not unique: "stuck" is the one reached by entering the curve without slipping
        back. A steady state found before on the same track (another speed) is tried first as the
        start of a vehicle without dry friction.

        Returns the state; raises :class:`RailhuntInputError` when no steady state is found.
        """
        if friction not in ("stuck", "free"):
            raise RailhuntInputError(f"friction must be 'stuck' or 'free', not {friction!r}")
        full = self.track
        unknowns, residuals, nk = self.steady_unknowns()
        stuck = friction == "stuck" and nk > 0
        last = getattr(self, "_last_steady", None)
        if x0 is None and not stuck and last is not None and np.array_equal(last[0], full):
            # continuation: the steady state found last on this track (another speed) as the start
            x, worst = self._newton(last[1], speed, unknowns, residuals, tol, max_iter)
            if np.all(np.isfinite(x)) and worst <= tol:
                self._last_steady = (full.copy(), x.copy())
                return x
        try:
            self.track = track_tables.straight_table()
            x = self.static_equilibrium(speed) if x0 is None else np.array(x0, dtype=float)
            if stuck:            # the split scheme's references at the straight-track state (FRICTION_START)
                K.vehicle_friction_start(0.0, x, self.args([0.0], [speed]))
            worst = 0.0
            done, df = 0.0, 1.0 / steps
            while done < 1.0:
                f = min(1.0, done + df)
                t = full.copy()
                t[1:] *= f
                self.track = t
                xn, worst = self._newton(x, speed, unknowns, residuals, tol, max_iter, stuck)
                if np.all(np.isfinite(xn)) and worst <= tol:
                    x, done = xn, f
                    df = min(2.0 * df, 1.0 / steps)
                elif df > 1.0 / (64 * steps):
                    df *= 0.5            # a contact closing (a flange): smaller steps from the last state
                else:
                    x = xn
                    break
            if stuck and np.all(np.isfinite(x)) and worst <= tol:
                self.track = full
                args = self.args([0.0], [speed])
                self.p[K.P_FRICTION_MODE] = K.FRICTION_FINISH      # K from the deformation (implicit update)
                K.vehicle_rhs(0.0, x, np.zeros(self.n_state), args)
                k0 = int(self.assembly.g[K.G_K0])
                x[k0:k0 + nk] = self.ref[0, :nk]
                self.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
                x, worst = self._newton(x, speed, unknowns, residuals, tol, max_iter)
        finally:
            self.track = full
            self.p[K.P_FRICTION_MODE] = K.FRICTION_RATE
        if not (np.all(np.isfinite(x)) and worst <= tol):
            raise RailhuntInputError(f"{self.description.source}: no steady state on its track at {speed:g} m/s "
                                     f"(largest acceleration left {worst:.3g}); a wheelset against its flange "
                                     "beyond the contact table, or a curve too sharp for the vehicle")
        self._last_steady = (full.copy(), x.copy())
        return x

    def _newton(self, x, speed, unknowns, residuals, tol, max_iter, stage=False):
        args = self.args([0.0], [speed])
        d = np.zeros(self.n_state)

        def f(xx):
            if not stage:
                return self.rhs(0.0, xx, speed)[residuals]
            self.p[K.P_FRICTION_MODE] = K.FRICTION_STAGE    # friction from the deformation since the references
            K.vehicle_rhs(0.0, np.asarray(xx, dtype=float), d, args)
            return d[residuals]

        x = x.copy()
        r = f(x)
        worst = float(np.max(np.abs(r))) if len(residuals) else 0.0
        if not np.isfinite(worst):
            return x, np.inf
        for _ in range(max_iter):
            if worst < 1e-3 * tol:
                break
            jac = np.empty((len(residuals), len(unknowns)))
            for j, u in enumerate(unknowns):
                xp = x.copy()
                xm = x.copy()
                xp[u] += 1e-8
                xm[u] -= 1e-8
                jac[:, j] = (f(xp) - f(xm)) / 2e-8
            if not (np.all(np.isfinite(jac)) and np.all(np.isfinite(r))):
                return x, np.inf                 # off the contact table: no step to take
            dx = np.linalg.lstsq(jac, -r, rcond=None)[0]
            lam = 1.0
            while lam > 1e-4:
                xn = x.copy()
                xn[unknowns] += lam * dx
                rn = f(xn)
                wn = float(np.max(np.abs(rn)))
                if np.isfinite(wn) and wn < worst:
                    break
                lam *= 0.5
            else:
                break
            x, r, worst = xn, rn, wn
        return x, worst

    def _no_equilibrium(self, x, speed) -> str:
        """Why :meth:`static_equilibrium` failed, in one line: the state that accelerates most, its
        unit, and the likeliest cause (a body whose weight nothing carries)."""
        d = self.rhs(0.0, x, speed)
        rates = np.flatnonzero(self.assembly.kinds == 1)
        k = int(rates[np.argmax(np.abs(d[rates]))])
        name, unit = self.assembly.states[k][0], self.assembly.states[k][1]
        name = name.removesuffix("_rate")
        acc_unit = unit.replace("/s", "/s²") if unit.endswith("/s") else f"{unit}/s"
        desc = self.description
        unsupported = unsupported_bodies(desc)
        cause = (f"nothing carries the weight of {', '.join(unsupported)} (no chain of vertical elements to a wheelset)" if unsupported
                 else "a suspension too soft for its load or a preload it cannot balance (a spring at its stop, "
                      "a clearance closed at rest), or a wheelset off its contact table")
        return (f"{desc.source}: no static equilibrium found at {speed:g} m/s: {name} accelerates at "
                f"{d[k]:.3g} {acc_unit}; likeliest cause: {cause}")


def python_kernel():
    """The kernel as plain Python (``.py_func``), with its callees also as plain Python."""
    return _PyKernel()


class _PyKernel:
    """Runs ``vehicle_eval`` uncompiled: swaps the kernel module's jitted helpers for their py_funcs."""

    def __call__(self, *args):
        import railhunt.vehicle.kernel as kmod
        names = [n for n in dir(kmod) if hasattr(getattr(kmod, n), "py_func")]
        saved = {n: getattr(kmod, n) for n in names}
        try:
            for n in names:
                setattr(kmod, n, saved[n].py_func)
            return saved["vehicle_eval"].py_func(*args)
        finally:
            for n, f in saved.items():
                setattr(kmod, n, f)


def unsupported_bodies(desc: VehicleDescription) -> list[str]:
    """Bodies free to move vertically whose weight no chain of vertical elements carries to a
    wheelset or the track (the likeliest reason a vehicle has no static equilibrium)."""
    carried = {w.name for w in desc.wheelsets} | {"track"}
    vertical = [e for e in desc.elements
                if e.direction == "z" or e.kind in ("centre_pivot", "side_bearer", "pendulum")]
    grew = True
    while grew:
        grew = False
        for e in vertical:
            ends = set(e.bodies)
            if ends & carried and not ends <= carried:
                carried |= ends
                grew = True
    return [b.name for b in desc.bodies if "z" in b.coordinates and not b.follows and b.name not in carried]

