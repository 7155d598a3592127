"""The report of any vehicle: one builder, one set of sections, run on the vehicle's assembled model
(:class:`~railhunt.vehicle.model.VehicleModel`; the Y25 is a :class:`~railhunt.vehicle.wagon.WagonModel`).

Every section runs the general studies (:mod:`railhunt.studies.vehicle_critical_speeds`,
:mod:`~railhunt.studies.perturbed_sweep`, :mod:`~railhunt.studies.vehicle_continuation`,
:mod:`~railhunt.studies.vehicle_chaos`, :mod:`~railhunt.studies.vehicle_kclear`,
:mod:`~railhunt.studies.vehicle_sensitivity`, :func:`~railhunt.studies.simulate.simulate_vehicle`).
What a section needs of the vehicle comes from its description: the contact tables it rolls, the
clearance stops it has, the parameters its sources call assumptions, its ``report_speeds``; the
table beside the seed paper appears where the description says it is the seed's wagon
(``[vehicle] reference = "seed"``). Each section may fail on its own (its error goes into the
report instead of stopping it).
"""
from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import numpy as np

from railhunt.report.page import (ReportResult, Section, _fmt, _html, _md_figure, _md_table, _ranges, _speed_ranges,
                                  provenance, safety_text)
from railhunt.errors import reraise_interrupt
from railhunt.report.sections import SECTIONS, report_sections
from railhunt.text import body_name as body_words
from railhunt.text import kmh, plain, speed_g, speed_pm

#: Durations of the sweep's runs and of the section's run [s] (quick, full): the Y25 report's.
RUN_DURATION = (20.0, 25.0)
#: Duration of each run of the cycle followed down through the report speeds [s] (the former
#: vehicle report's).
CYCLE_DURATION = 10.0
#: Speeds of the sweep (quick, full) up to SWEEP_TOP × the linear critical speed.
SWEEP_POINTS = (28, 56)
SWEEP_TOP = 1.4
#: The assessment's speeds (quick, full) as fractions of the linear critical speed, where the
#: description gives no ``assessment_speeds``; its track: ERRI B176 low level, seed 0, 1 km.
ASSESS_FRACTIONS = ((0.4, 0.6, 0.8, 1.0), (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0))
ASSESS_PSD = "erri-low"
ASSESS_LENGTH = 1000.0
#: Sections whose results the others read (the linear and nonlinear critical speeds, the sweep):
#: they run first, one after the other; the rest run side by side (:func:`build_report`).
FIRST = ("contact", "critical", "sweep", "frequency")
#: One figure is drawn at a time (:meth:`Builder.fig`).
_DRAWING = threading.Lock()
#: Width to which the end of every cycle is bisected (quick, full) [m/s]: the half bracket, 0.08 and
#: 0.02 m/s on the Y25, is within the Y25 chain's former report's (0.15 and 0.04 m/s).
NONLINEAR_TOL = (0.25, 0.05)


class _Stopped(BaseException):
    """A section running beside others stops: the report is being stopped (not a section's error)."""


def _num(v):
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


class Builder:
    """Runs the sections on ``model`` into ``out_dir``; ``numbers`` and ``store`` collect results."""

    def __init__(self, model, out_dir: Path, *, quick: bool, dt=None, scheduler=None, progress=None):
        self.model = model
        self.desc = model.description
        self.out = Path(out_dir)
        self.data = self.out / "data"
        self.data.mkdir(parents=True, exist_ok=True)
        self.quick = quick
        self.dt = dt
        self.scheduler = scheduler
        self.progress = progress or (lambda label: None)
        self.sections: list[Section] = []
        self.numbers: dict = {"vehicle": self.desc.name, "source": str(self.desc.source),
                              "dt_s": "automatic" if dt is None else float(dt)}
        self.store: dict = {}
        #: Guards what the sections compute on first use and share (the linear stability, the
        #: report speeds): sections side by side ask for them at once (:meth:`run_side_by_side`).
        self._shared = threading.RLock()

    # -- plumbing ----------------------------------------------------------------------------------
    def paper(self, what: str) -> str:
        """A caption's pointer to the paper's ``what`` (" (the paper's Fig. 14)") for the paper's wagon,
        nothing for another vehicle: the paper's figures show the Y25 only."""
        return f" (the paper's {what})" if is_seed(self.model) else ""

    def fig(self, section: Section, draw, name: str, caption: str):
        """Draw ``draw()`` (a result's ``.plot``) into ``name``: one figure at a time, since
        matplotlib's pyplot state is not thread-safe and sections run side by side."""
        from railhunt.plots.vehicle import save_figure

        with _DRAWING:
            save_figure(draw(), self.out / name)
        section.figures.append((name, caption))

    def run_side_by_side(self, keys, threads=None):
        """The sections ``keys`` on ``threads`` threads (:func:`build_report`), each on a copy of
        this builder whose model has scratch of its own; what they share and compute on first use
        (the linear stability, the report speeds) is computed once, by the first that asks."""
        import copy

        from railhunt.solver.threads import default_threads, run_threads

        if not keys:
            return
        n = default_threads(threads)
        cancel = threading.Event()

        def say(label):
            if cancel.is_set():               # a section beside it raised, or Ctrl-C: stop here
                raise _Stopped
            self.progress(label)

        def piece(key):
            twin = copy.copy(self)            # the same page, numbers and store; its own model
            if n > 1:
                twin.model, twin.progress = self.model.thread_copy(), say
            return lambda: twin.step(key, getattr(twin, key))

        # the longest first, so that the short ones fill the other thread
        longest = ("chaos", "kclear", "continuation", "bifurcation", "sensitivity", "assessment", "run")
        keys = sorted(keys, key=lambda k: longest.index(k) if k in longest else len(longest))
        run_threads([piece(k) for k in keys], n, cancel=cancel)

    def step(self, key: str, fn):
        import html
        import traceback

        s = Section(SECTIONS[key], key=key)
        self.progress(s.title)
        t = time.perf_counter()
        try:
            fn(s)
        except Exception as exc:    # one failed analysis must not lose the others
            reraise_interrupt(exc)  # but a Ctrl-C stops the report
            s.error = f"{type(exc).__name__}: {exc}"
            s.text.append("This analysis failed: `" + s.error + "`.")
            s.text.append("<pre>" + html.escape(traceback.format_exc(limit=4)) + "</pre>")
        if key == "run" and "run_speeds" in self.store:
            s.title = self.title(key)
        s.wall_s = time.perf_counter() - t
        self.sections.append(s)

    def title(self, key: str) -> str:
        if key == "run":
            return f"A run at {self.run_speeds()[0]:g} m/s"
        return SECTIONS[key]

    @property
    def duration(self) -> float:
        return RUN_DURATION[0 if self.quick else 1]

    def linear(self):
        """The linear stability (eigenvalues) of the critical section, or computed here (coarse)."""
        if "critical" in self.store:
            return self.store["critical"].linear
        with self._shared:
            if "linear" not in self.store:
                from railhunt.studies.vehicle_hunting import linear_stability

                self.progress("eigenvalues")
                self.store["linear"] = linear_stability(self.model, 10.0, 250.0, n_grid=25)
            return self.store["linear"]

    def linear_speed(self) -> float:
        v = self.linear().critical_speed
        return float(v) if np.isfinite(v) else math.nan

    def run_speeds(self) -> list[float]:
        """The description's ``report_speeds``, else midway between the
        nonlinear and the linear critical speed (or 0.6 × the linear one)."""
        with self._shared:
            if "run_speeds" not in self.store:
                rs = list(self.desc.report_speeds)
                if rs:
                    speeds = rs
                else:
                    lin = self.linear_speed()
                    nl = self.numbers.get("nonlinear_critical_speed_m_s")
                    v = 0.5 * (nl + lin) if _num(nl) and np.isfinite(lin) and nl < lin else 0.6 * lin
                    speeds = [round(float(v), 1)] if np.isfinite(v) else [20.0]
                self.store["run_speeds"] = speeds
            return self.store["run_speeds"]

    def assessment_speeds(self) -> list[float]:
        """The description's ``assessment_speeds`` (``--quick``: every other one, the last kept),
        else :data:`ASSESS_FRACTIONS` of the linear critical speed; none without either [m/s]."""
        given = list(self.desc.assessment_speeds)
        if given:
            return given if not self.quick else given[::2] + ([given[-1]] if (len(given) - 1) % 2 else [])
        lin = self.linear_speed()
        return [round(f * lin, 1) for f in ASSESS_FRACTIONS[0 if self.quick else 1]] if np.isfinite(lin) else []

    # -- sections ----------------------------------------------------------------------------------
    def contact(self, s: Section):
        from railhunt.studies.perturbed_sweep import contact_tables

        def geometry(a):
            parts = [f"{a['wheel']} on {a['rail']}"] if "wheel" in a and "rail" in a else []
            # a built-in rail comes inclined (its geometry's own inclination is 0): the track's is
            # rail_inclination, where the vehicle's table gives it
            incl = a.get("rail_inclination", a.get("inclination"))
            for key, what in (("gauge_mm", "gauge {:g} mm"), ("tape_circle_distance_mm", "tape circles {:g} mm")):
                if key in a:
                    parts.append(what.format(float(a[key])))
            if incl is not None:
                parts.append(f"rail inclination 1:{float(incl):g}" if float(incl) else "upright rail")
            return ", ".join(parts)

        tables = contact_tables(self.model)
        amps = np.array([1.0, 2.0, 3.0, 4.0])
        if not tables:
            s.text.append("The vehicle's contact is given as a table that railhunt does not roll from profiles; "
                          "there is no profile geometry to show.")
            return
        for k, (name, formulation, table) in enumerate(tables):
            tg, _ = table.conicity(amps)
            if k == 0:
                self.numbers["conicity"] = dict(zip(amps.tolist(), np.asarray(tg).tolist()))
            a = table.attrs
            s.text.append(f"**{name}** ({formulation} contact{': ' + geometry(a) if geometry(a) else ''}). "
                          "Equivalent conicity "
                          "(EN 15302 method): " + ", ".join(f"{x:g} mm: {t:.3f}" for x, t in zip(amps, tg))
                          + ". Two-point contact at y = "
                          + (", ".join(f"[{lo:+.2f}, {hi:+.2f}]" for lo, hi in table.two_point_ranges) or "none")
                          + " mm.")
            fname = "contact.png" if k == 0 else f"contact_{name}_{formulation}.png"
            self.fig(s, table.plot, fname, f"Contact geometry table {name} (Δr, contact angles, roll, Hertz axes, "
                                             "f11, contact points)")

    def critical(self, s: Section):
        from railhunt.studies import vehicle_critical_speeds as VC
        from railhunt.studies import vehicle_hunting as H

        cs = VC.critical_speeds(self.model, quick=self.quick, dt=self.dt, tol=NONLINEAR_TOL[0 if self.quick else 1],
                                progress=lambda label: self.progress(f"critical speeds: {label}"))
        self.store["critical"] = cs
        sm = cs.summary()
        self.numbers.update({k: v for k, v in sm.items() if k not in ("vehicle", "status", "message")})
        self.numbers.update(critical_speed_status=cs.status, critical_speed_message=cs.message)
        lin, nl = cs.linear, cs.nonlinear
        from railhunt.fileio import write_netcdf_atomic

        write_netcdf_atomic(cs.to_xarray(), self.data / "branches.nc")
        write_netcdf_atomic(lin.to_xarray(), self.data / "linear.nc")
        body = sm["linear_critical_mode_body"]
        s.text.append(f"**Linear critical speed** (eigenvalues of the assembled right-hand side at the static "
                      f"equilibrium, every dry-friction element sticking): {speed_pm(sm['linear_critical_speed_m_s'])}, "
                      f"{_fmt(sm['linear_critical_frequency_hz'])} Hz, the mode in which "
                      f"{body_words(body) if body else 'no body'} moves most ({lin.dominant_state}).")
        st = nl.settings
        found = (f"{speed_pm(nl.critical_speed, nl.uncertainty)} ({nl.bracket[0]:.2f}–{nl.bracket[1]:.2f} m/s), "
                 f"{'+'.join(nl.bodies) or 'no body'} hunting at {nl.frequency_hz:.2f} Hz"
                 if np.isfinite(nl.critical_speed) else plain(nl.message))
        s.text.append(f"**Nonlinear critical speed** (the lowest speed at which a cycle is sustained, as "
                      f"`railhunt critical-speed` computes it): {found}. Every cycle met is followed down from "
                      f"{cs.start_speed:.1f} m/s in {st.get('step_m_s', 5.0):g} m/s steps, each run continuing from "
                      f"the last state, and its end is bisected; cycles of perturbed starts (every wheelset, each "
                      f"bogie alone, the bogies opposite) every {H.PROBE_EVERY * st.get('step_m_s', 5.0):g} m/s are "
                      f"followed as branches of their own. Sustained: a wheelset oscillates by more than "
                      f"{1e3 * st.get('threshold_m', H.HUNTING_THRESHOLD):g} mm (half the peak-to-peak motion over "
                      f"the last {st.get('window_s', 2.0):g} s), within {100 * H.SETTLED_TOL:g} % of the window before.")
        for what, res in (("Onset of hunting of the perturbed vehicle (5 mm)", cs.onset),
                          ("Second saddle node (the small cycle's end)", cs.upper)):
            if res is not None:
                s.text.append(f"**{what}** ({res.status}): {plain(res.message)}.")
        if cs.status != "ok":
            s.text.append(f"Status {cs.status}: {plain(cs.message)}.")
        rows = []
        for b in nl.branches:
            f = b.lowest.frequency if b.lowest is not None else math.nan
            rows.append([str(b.index), b.origin, "+".join(b.bodies) or "–", _fmt(b.bracket[0]), _fmt(b.bracket[1]),
                         b.end, _fmt(f)])
        s.tables.append((["branch", "found by", "hunting at its end", "no cycle at [m/s]", "cycle at [m/s]", "end",
                          "frequency [Hz]"], rows))
        self.fig(s, nl.plot, "branch_down.png", "Every cycle followed down in speed: the largest amplitude (max |y| "
                                                  "over the last window) of each run on it; shaded: each branch's end "
                                                  "bracket")
        self.fig(s, lin.plot, "eigenvalues.png", "Damping ratio and frequency of the hunting modes versus speed "
                                                   "(linearised, friction sticking), each named by the body that "
                                                   "moves most in it")

    def sweep_speeds(self) -> np.ndarray:
        from railhunt.studies.perturbed_sweep import sweep_speeds

        lin = self.linear_speed()
        top = SWEEP_TOP * lin if np.isfinite(lin) else max(list(self.desc.report_speeds) or [50.0])
        return sweep_speeds(top, SWEEP_POINTS[0 if self.quick else 1])

    def sweep(self, s: Section):
        from railhunt.fileio import write_netcdf_atomic
        from railhunt.studies.perturbed_sweep import WINDOW, perturbed_sweep

        speeds = self.sweep_speeds()
        res = perturbed_sweep(self.model, speeds, duration=self.duration, dt=self.dt,
                              progress=lambda v, r: self.progress(f"sweep: {v:g} m/s, {r.status}"))
        self.store["sweep"] = res
        write_netcdf_atomic(res.to_xarray(), self.data / "sweep.nc")
        kinds = res.hunting_kind()
        prim = _ranges(res.speeds, kinds, "primary")
        sec = _ranges(res.speeds, kinds, "secondary")
        self.numbers["primary_hunting_m_s"] = prim
        self.numbers["secondary_hunting_m_s"] = sec
        frames = [b for b in res.bodies if b in res.frames]
        bog = [float(np.nanmax([res.column(b)[k] for b in frames])) for k, kk in enumerate(kinds)
               if kk == "primary" and frames]
        self.numbers["bogie_amplitude_m"] = (float(np.nanmin(bog)), float(np.nanmax(bog))) if bog else None
        bad = sorted(res.stopped())
        self.numbers["sweep_stopped_m_s"] = bad
        step = float(speeds[1] - speeds[0]) if speeds.size > 1 else math.nan
        s.text.append(f"Perturbed runs ({speeds.size} speeds, {step:g} m/s apart up to {SWEEP_TOP:g} × the linear "
                      f"critical speed, {self.duration:g} s each from {1e3 * res.perturb_y:g} mm lateral displacement "
                      "of every wheelset; `railhunt simulate` at each speed). The table gives each body's oscillation "
                      f"amplitude (half the peak-to-peak lateral motion over the last {WINDOW:g} s) and, apart, the "
                      "largest offset: dry friction can hold a body off-centre without any oscillation (max |y| is "
                      "the two added). A frequency is given only where a wheelset oscillates by more than the hunting "
                      "threshold. The running-safety columns are maxima over the last "
                      f"{WINDOW:g} s: Y/Q and |ΣY| as 2 m sliding means against Nadal's and Prud'homme's limits, the "
                      "bogie-frame and carbody lateral accelerations at their centres of mass. "
                      f"Primary hunting (a bogie frame carries the largest oscillation): {_speed_ranges(prim)}; "
                      f"secondary hunting (a wheelset does): {_speed_ranges(sec)}. Runs that stopped: "
                      f"{', '.join(f'{v:g} m/s' for v in bad) or 'none'}.")
        if res.step_notes:
            s.text.append("Runs whose automatic step the check did not show: "
                          + "; ".join(f"{v:g} m/s: {n}" for v, n in sorted(res.step_notes.items())) + ".")
        s.tables.append(sweep_table(res))
        self.fig(s, res.plot, "limit_cycles.png", "Oscillation amplitude and offset of every body versus speed"
                                                    + self.paper("Fig. 11 shows max |y|, the two together"))

    def frequency(self, s: Section):
        from railhunt.studies.perturbed_sweep import frequency_versus_speed

        res = frequency_versus_speed(self.store["sweep"], self.model)
        self.store["frequency"] = res
        s.text.append(plain(res.message) + ".")
        self.fig(s, res.plot, "frequency.png", "Dominant hunting frequency versus speed, with Klingel's kinematic "
                                                 "frequency" + self.paper("Fig. 17"))

    def bifurcation(self, s: Section):
        from railhunt.fileio import write_netcdf_atomic
        from railhunt.studies.vehicle_bifurcation import bifurcation_diagram

        lin = self.linear_speed()
        speeds = [v for v in self.sweep_speeds() if not np.isfinite(lin) or v >= 0.25 * lin]
        v_on = round(1.05 * lin, 1) if np.isfinite(lin) else max(speeds)
        res = bifurcation_diagram(self.model, speeds, on_cycle_speed=v_on, duration=self.duration, dt=self.dt,
                                  progress=lambda v, r: self.progress(f"bifurcation: {v:g} m/s"))
        self.store["bifurcation"] = res
        write_netcdf_atomic(res.to_xarray(), self.data / "bifurcation.nc")
        lo, hi = res.coexistence_range()
        self.numbers["coexistence_m_s"] = (lo, hi)
        s.text.append(f"Runs of {self.duration:g} s at {len(speeds)} speeds from 0.25 × the linear critical speed, "
                      f"started off the cycle (5 mm at every wheelset) and on it (the state a run settled in at "
                      f"{v_on:g} m/s, 1.05 × the linear critical speed). " + plain(res.message) + ".")
        self.fig(s, res.plot, "bifurcation.png", f"Local maxima of {res.body}'s lateral displacement, runs started "
                                                   "on and off the large cycle")

    def continuation(self, s: Section):
        from railhunt.fileio import write_netcdf_atomic
        from railhunt.report.branch import branch_section
        from railhunt.studies.vehicle_continuation import fold_below_cycle

        cs = self.store["critical"]
        nl = cs.nonlinear
        if nl.lowest is None or not np.isfinite(nl.critical_speed):
            s.text.append("Not computed: the critical speeds found no sustained cycle to start a branch from.")
            return
        b = nl.branches[nl.lowest]
        fc = fold_below_cycle(self.model, b, below=max(10.0, b.bracket[0] - 5.0), max_points=10 if self.quick else 60,
                              workers=-1, progress=lambda d: self.progress(f"branch: {d['parameter']:.2f} m/s, "
                                                                           f"{d['points']} orbits"))
        self.numbers["continuation_fold_m_s"] = fc.fold_speed if np.isfinite(fc.fold_speed) else None
        self.numbers["continuation_status"] = fc.status
        if fc.branch is None:
            s.text.append(f"Not computed: {plain(fc.message)}.")
            return
        sec = branch_section(fc.branch, start=f"the lowest cycle of the critical speeds' branch {b.index}, settled at "
                                              f"{fc.start_speed:.2f} m/s",
                             reference=(nl.critical_speed, "the nonlinear critical speed of section Critical speeds, "
                                                           f"± {nl.uncertainty:.2f} m/s"))
        self.numbers["branch"] = sec["numbers"]
        s.text += sec["text"]
        s.tables += sec["tables"]
        if sec["figure"]:
            write_netcdf_atomic(fc.branch.to_xarray(), self.data / "branch.nc")
            self.fig(s, fc.branch.plot, "branch.png", "Branch of cycles by continuation: amplitude against speed, "
                                                        "stable solid, unstable dashed, folds marked")

    def chaos(self, s: Section):
        from railhunt.fileio import write_netcdf_atomic
        from railhunt.studies import vehicle_chaos as C

        lin = self.linear_speed()
        if not np.isfinite(lin):
            s.text.append("Not computed: the vehicle has no linear critical speed below 250 m/s to place the scan.")
            return
        fr = C.QUICK_FRACTIONS if self.quick else C.FULL_FRACTIONS
        speeds = [round(f * lin, 1) for f in fr]
        # quick: shorter runs, and the exponent averaged over half the time (its standard error,
        # printed, about √2 larger)
        kw = dict(duration=25.0, transient=10.0, lyapunov_time=15.0) if self.quick else {}
        # the motion at the seed's 5e-5 s unless --dt: its Poincaré points are told apart at 1e-3 of the
        # amplitude, finer than the automatic step's error on the Y25 (0.5 ms: every speed quasi-periodic)
        dt = self.dt if self.dt is not None else C.MOTION_DT
        # --scheduler sends the speeds to Dask (or "serial": one after the other); default threads
        sched = self.scheduler() if callable(self.scheduler) else self.scheduler
        if sched is not None:
            kw["scheduler"] = sched

        def say(*v):            # a speed as it starts (threads), or speeds done of all (Dask)
            self.progress(f"chaos: {v[0]:g} m/s" if len(v) == 1 else f"chaos: {v[0]} of {v[1]} speeds")

        res = C.chaos_scan(self.model, speeds, dt=dt, progress=say, **kw)
        self.store["chaos"] = res
        write_netcdf_atomic(res.to_xarray(), self.data / "chaos.nc")
        self.numbers["chaos_from_m_s"] = res.chaos_onset()
        se = np.asarray(res.dataset["lyapunov_standard_error"].values, dtype=float)
        rows = [[f"{v:g}", f"{kmh(v):.0f}", lab, _fmt(float(lam), 3), _fmt(float(e), 2)]
                for v, lab, lam, e in zip(res.speeds, res.labels, res.lyapunov_exponents, se)]
        s.tables.append((["V [m/s]", "V [km/h]", "motion", "largest Lyapunov exponent [1/s]", "its standard error [1/s]"],
                         rows))
        s.text.append(f"Speeds at {', '.join(f'{f:g}' for f in fr)} × the linear critical speed. "
                      + plain(res.message) + f". The Lyapunov exponent is a finite-size estimate (5 µm separation, averaged "
                      f"over {kw.get('lyapunov_time', C.LYAPUNOV_TIME):g} s) "
                      "whose two trajectories are integrated with error control: an elastic contact's normal force "
                      "jumps when a contact closes, and a fixed step misses that jump's effect on the separation "
                      f"(docs/seed-comparison.md §3). The motion itself is the vehicle's run at a fixed {dt:g} s"
                      + ((self.paper("step") + ".") if self.dt is None else " (--dt)."))
        self.fig(s, res.plot, "chaos.png", "Poincaré values (leading wheelset's lateral velocity through 0) and "
                                             "Lyapunov exponents versus speed, coloured by class")
        top = [round(f * lin, 1) for f in np.linspace(C.DIVERGENCE_FRACTIONS[0], C.DIVERGENCE_FRACTIONS[1],
                                                      6 if self.quick else 16)]
        div = C.divergence_speed(self.model, speeds=top, dts=(5e-5,) if self.quick else (5e-5, 2.5e-5),
                                 duration=self.duration, progress=lambda v: self.progress(f"divergence: {v:g} m/s"))
        self.store["divergence"] = div
        write_netcdf_atomic(div.to_xarray(), self.data / "divergence.nc")
        self.numbers["divergence"] = ", ".join(
            f"dt {d:g} s: " + (f"none up to {speed_g(np.max(div.speeds))}" if not np.isfinite(v) else speed_g(v))
            for d, v in div.divergence_speeds.items())
        s.text.append(plain(div.message) + ".")
        self.fig(s, div.plot, "divergence.png", "Runs at the highest speeds, per fixed RK4 step")

    def kclear(self, s: Section):
        from railhunt.studies import vehicle_kclear as KC

        keys = KC.impact_stiffness_keys(self.model)
        if not keys:
            s.text.append("Not computed: the vehicle has no clearance stops (no element of kind kolsch, clearance or "
                          "side_bearer with a finite clearance and an impact stiffness given by a parameter).")
            return
        speed = self.run_speeds()[0]
        # one thread: the report's sections already run side by side on the cores, and the continuation
        # beside this section is the report's longest (threads here would take its share of them)
        res = KC.impact_stiffness_study(self.model, keys[0], speed=speed, quick=self.quick, dt=self.dt,
                                        tol=NONLINEAR_TOL[0 if self.quick else 1],
                                        duration=self.duration, threads=1,
                                        progress=lambda label: self.progress(f"impact stiffness: {label}"))
        self.store["kclear"] = res
        self.numbers["kclear"] = res.summary()
        s.text.append(plain(res.message) + ".")
        if len(keys) > 1:
            s.text.append("Other impact stiffnesses of the description, not varied: " + ", ".join(keys[1:]) + ".")
        s.tables.append(res.rows())
        self.fig(s, res.plot, "kclear.png", "Nonlinear critical speed and oscillation per impact stiffness"
                                              + self.paper("Figs. 19, 21"))

    def sensitivity(self, s: Section):
        from railhunt.studies import vehicle_sensitivity as VS

        res = VS.sensitivity_study(self.model, quick=self.quick, dt=self.dt,
                                   progress=lambda label: self.progress(f"sensitivity: {label}"))
        self.store["sensitivity"] = res
        if not res.labels:
            s.text.append(f"Not computed: {plain(res.message)}.")
            return
        big = res.largest(2)
        if big:
            self.numbers["sensitivity_largest"] = big
        s.tables.append(res.rows())
        s.text.append(plain(res.message) + ".")
        self.fig(s, res.plot, "sensitivity.png", "Sensitivity of the critical speeds to the assumed parameters")

    def assessment(self, s: Section):
        from railhunt.fileio import write_netcdf_atomic
        from railhunt.studies.assessment import CRITERIA, LEAD_IN, TAPER, TrackSpec, assess

        speeds = self.assessment_speeds()
        if not speeds:
            s.text.append("Not computed: the description gives no `assessment_speeds` and the vehicle has no linear "
                          "critical speed below 250 m/s to place them.")
            return
        spec = TrackSpec(psd=ASSESS_PSD, seed=0, length=ASSESS_LENGTH)
        sched = self.scheduler() if callable(self.scheduler) else self.scheduler
        res = assess(self.model, speeds, spec, dt=self.dt, scheduler=sched or "serial",
                     progress=lambda done, total: self.progress(f"assessment: {done} of {total} speeds"))
        self.store["assessment"] = res
        write_netcdf_atomic(res.to_xarray(), self.data / "assessment.nc")
        irr = spec.irregularities()
        irr.write_csv(self.data / "assessment_track.csv")
        passes = res.speed_passes()
        self.numbers["assessment"] = {
            "track": res.track_label, "status": res.status, "speeds_m_s": [float(v) for v in res.speeds],
            "passes_m_s": [float(v) for v in res.speeds[passes]], "fails_m_s": [float(v) for v in res.speeds[~passes]],
            "first_failure": (res.failures() or [None])[0]}
        where = ("the description's `assessment_speeds`" if self.desc.assessment_speeds else
                 f"{', '.join(f'{f:g}' for f in ASSESS_FRACTIONS[0 if self.quick else 1])} × the linear critical speed")
        s.text.append(f"EN 14363 / UIC 518 running stability and safety per bogie (limits and clauses as quoted in "
                      f"`railhunt.standards.en14363`) at {len(speeds)} speeds ({where}), each run from the static "
                      f"equilibrium over {LEAD_IN:g} m of perfect track and then the irregular section ({res.track_label}, "
                      f"faded in and out over {TAPER:g} m); `railhunt assess` at each speed. Stability: ΣY rms and the "
                      "bogie-frame lateral acceleration rms over 100 m in 10 m steps, band-passed f0 ± 2 Hz; safety: "
                      "(Y/Q) and |ΣY| as 2 m sliding means, ΔQ/Q0. " + plain(res.message) + ".")
        head, rows, _ = res.rows()          # the notes of runs not "ok" are in the message above
        s.tables.append((head, rows))
        s.text.append("Values per speed and bogie in `data/assessment.nc`, the track in `data/assessment_track.csv` "
                      "(the file `railhunt assess --track` reads).")
        for name in res.quantities():
            self.fig(s, lambda name=name: res.plot(name), f"assessment_{name}.png",
                     f"{CRITERIA[name]['label']} of each bogie against speed, with its limit; failures marked")
        self.fig(s, irr.plot, "assessment_track.png", f"The irregular track: {res.track_label}")

    def run(self, s: Section):
        from railhunt.fileio import write_netcdf_atomic
        from railhunt.studies import vehicle_hunting as H
        from railhunt.studies.simulate import simulate_vehicle

        speeds = self.run_speeds()
        v = float(speeds[0])
        r = simulate_vehicle(self.model, v, self.duration, dt=self.dt)
        tag = f"{v:g}".replace(".", "_")
        r.save(self.data / f"run_{tag}ms", plots=False)
        amp = r.oscillation_amplitudes(5.0)
        s.text.append(f"{speed_g(v)} from 5 mm at every wheelset, {self.duration:g} s ({r.method}, step "
                      f"{1e3 * r.options.get('dt', math.nan):.4g} ms): {plain(r.message)}; real-time factor "
                      f"{r.realtime_factor:.1f}. Oscillation amplitude (half peak-to-peak) over the last 5 s: "
                      + ", ".join(f"{b} {1e3 * a:.2f} mm" for b, a in amp.items())
                      + f". Time histories in `data/run_{tag}ms/result.nc` and `result.csv`.")
        s.text.append(safety_text(r.safety(5.0)))
        self.numbers["run"] = {"speed_m_s": v, "status": r.status, "oscillation_m": amp, "dt_s": r.options.get("dt"),
                               "safety": {k: x for k, x in r.safety(5.0).items() if isinstance(x, (int, float))}}
        for kind, cap in (("lateral", f"Lateral displacements at {v:g} m/s" + self.paper("Fig. 16")),
                          ("loops", f"Primary suspension force–displacement loops at {v:g} m/s" + self.paper("Fig. 14")),
                          ("safety", f"Y/Q per wheel against Nadal's limit, ΣY per axle against Prud'homme's, "
                                     f"lateral accelerations at {v:g} m/s")):
            if kind in r.figures():
                self.fig(s, lambda kind=kind: r.plot(kind), f"run_{tag}_{kind}.png", cap)
        if len(speeds) < 2:
            return
        # several report speeds: the cycle followed from the highest down, each run continuing from
        # the last (several cycles coexist, and a larger jump in speed can land on another one)
        # runs of 10 s: the Cooperrider car's lowest cycle ends at 52.11–52.27 m/s with 10 and 20 s
        lc = H.limit_cycles(self.model, sorted(speeds, reverse=True), duration=CYCLE_DURATION, max_step=5.0, dt=self.dt,
                            progress=lambda v_, r_: self.progress(f"limit cycles: {v_:g} m/s"))
        write_netcdf_atomic(lc.to_xarray(), self.data / "limit_cycles.nc")
        self.numbers["limit_cycles"] = {f"{v_:g}": dict(zip(lc.names, a.tolist()), frequency_hz=f)
                                        for v_, a, f in zip(lc.speeds, lc.amplitudes, lc.frequencies)}
        s.text.append(f"**The cycle at the report speeds**, followed from {max(speeds):g} m/s down in steps of at most "
                      f"5 m/s, each run of {CYCLE_DURATION:g} s continuing from the last: max |y| over the last 2 s of "
                      "the leading wheelset and the frame of each bogie, and the frequency of the coordinate moving "
                      "most.")
        header = ["speed [m/s]"] + [f"{n} [mm]" for n in lc.names] + ["frequency [Hz]", "status"]
        s.tables.append((header, [[f"{v_:g}"] + [_fmt(1e3 * a) for a in amps] + [_fmt(f), st]
                                  for v_, amps, f, st in zip(lc.speeds, lc.amplitudes, lc.frequencies, lc.status)]))
        self.fig(s, lc.plot, "limit_cycles_report_speeds.png", "The cycle at the report speeds, followed down")


def sweep_table(res) -> tuple[list[str], list[list[str]]]:
    """Header and rows of a :class:`~railhunt.studies.perturbed_sweep.PerturbedSweep` (as
    :func:`railhunt.report.tables.sweep_table` gives the Y25's)."""
    from railhunt.report.tables import _largest_offset, _limit, _num

    nadal = _limit(res.safety["nadal_limit"])
    prud = _limit(res.safety["prudhomme_limit"])
    header = (["V [m/s]", "V [km/h]"] + [f"{b} [mm]" for b in res.bodies]
              + ["largest offset [mm]", "f [Hz]", f"Y/Q 2 m (Nadal {_num(nadal, 2)})",
                 f"ΣY 2 m [kN] (Prud'homme {_num(1e-3 * prud, 1)})", "bogie ÿ [m/s²]", "carbody ÿ [m/s²]", "hunting"])
    kinds = res.hunting_kind()
    hunting = res.hunting_mask()
    sf = res.safety
    rows = []
    for k, v in enumerate(res.speeds):
        rows.append([f"{v:g}", f"{kmh(v):.0f}"] + [_num(1e3 * a, 2) for a in res.oscillation[k]]
                    + [_largest_offset(res.offset[k], list(res.bodies)),
                       _num(res.frequency_hz[k] if hunting[k] else math.nan, 2), _num(sf["y_over_q_2m_max"][k], 2),
                       _num(1e-3 * sf["track_shifting_force_2m_max"][k], 1), _num(sf["bogie_acceleration_max"][k], 2),
                       _num(sf["carbody_acceleration_max"][k], 2), kinds[k]])
    return header, rows


def _parameter_rows(model) -> list[list[str]]:
    desc = model.description
    if desc.parameter_kind == "y25":
        from railhunt.vehicle.parameters import describe

        return [list(r) for r in describe(model.params)]
    out = []

    def walk(d, prefix):
        for k, v in d.items():
            key = f"{prefix}{k}"
            if isinstance(v, dict):
                walk(v, key + ".")
            else:
                out.append([key, v, desc.units.get(key, ""), desc.sources.get(key, "")])
    walk(desc.parameters, "")
    return out


def is_seed(model) -> bool:
    """The description is the seed paper's wagon (``[vehicle] reference = "seed"``): the report
    then compares its numbers with the paper's."""
    return getattr(model.description, "reference", "") == "seed"


def _markdown(res: ReportResult, model, params_file=None) -> str:
    desc = model.description
    computed = [s.title for s in res.sections]
    scope = ("Quick report" if res.quick else "Full report") if res.complete else (
        f"Partial report ({', '.join(computed)}){', quick settings' if res.quick else ''}")
    rows = provenance(description=desc.source)
    if desc.parameter_kind == "y25":
        rows.append(("parameter file", str(Path(params_file).resolve()) if params_file
                     else "embedded default (railhunt/data/y25_empty.toml)"))
    lines = [f"# railhunt report: {desc.name}", "", " · ".join(f"{k}: {v}" for k, v in rows), ""]
    if desc.description:
        lines += [desc.description, ""]
    lines += [f"{scope}, {res.wall_s / 60:.1f} min on this machine. The vehicle: {model.n_state} states, "
              f"{len(desc.wheelsets)} wheelsets, {len(desc.bodies)} other bodies, {len(desc.elements)} elements. "
              "Every number below is computed by railhunt from the description; nothing is tuned to a reference.", ""]
    if res.bands:
        from railhunt.report.bands import band_paragraph, band_rows

        header, brows = band_rows(res.numbers, res.bands, seed=is_seed(model))
        if brows:
            lines += ["## The headline numbers with their bands", "", band_paragraph(res.bands, seed=is_seed(model)), ""]
            lines += _md_table(header, brows)
    if is_seed(model):
        from railhunt.report.seed import SEED_CITATION, comparison_rows, differences
        from railhunt.studies.bands import with_bands

        crows = comparison_rows(with_bands(res.numbers, res.bands) if res.bands else res.numbers)
        if crows:
            lines += ["## This model beside the paper", "", f"The paper: {SEED_CITATION} (its §4–5).", ""]
            lines += _md_table(["quantity", "railhunt", "paper", "source / note"], crows)
            diff = differences(res.numbers)
            if diff:
                lines += [diff, ""]
    for s in res.sections:
        lines += [f"## {s.title}", "", f"*{s.wall_s:.0f} s*", ""]
        lines += [t + "\n" for t in s.text]
        for header, rows_ in s.tables:
            lines += _md_table(header, rows_)
        for f, cap in s.figures:
            lines += _md_figure(f, cap)
    lines += ["## Parameters", ""]
    lines += _md_table(["key", "value", "unit", "meaning or source"], _parameter_rows(model))
    lines += ["## Where the time went", ""]
    lines += _md_table(["section", "wall time [s]"], [[s.title, f"{s.wall_s:.1f}"] for s in res.sections]
                       + [["whole report", f"{res.wall_s:.1f}"]])
    return "\n".join(lines) + "\n"


def write_report(res: ReportResult, model, params_file=None) -> None:
    """Write ``report.md``, ``report.html`` and ``numbers.json`` of a finished build."""
    import json

    from railhunt.fileio import jsonable, write_text_atomic

    out = Path(res.out_dir)
    md = _markdown(res, model, params_file)
    write_text_atomic(out / "report.md", md)
    write_text_atomic(out / "report.html", _html(md, title=f"railhunt report: {model.name}"))
    numbers = dict(res.numbers, sections=[s.title for s in res.sections],
                   section_wall_s={s.title: s.wall_s for s in res.sections}, wall_s=res.wall_s)
    if res.bands:
        from railhunt.studies.bands import with_bands

        numbers = with_bands(numbers, res.bands)
    # the sections finish in any order on two threads: their numbers are written in the order of their
    # names, so that two reports of a vehicle differ only where their numbers do (the tables inside
    # keep their own order: section_wall_s is the page's)
    write_text_atomic(out / "numbers.json", json.dumps(jsonable({k: numbers[k] for k in sorted(numbers)}), indent=2))


def build_report(model, out_dir, *, quick: bool = False, sections=None, dt: float | None = None, bands=None,
                 scheduler=None, progress=None, params_file=None, threads: int | None = None) -> ReportResult:
    """Run the report's sections on ``model`` and write ``report.md``, ``report.html``,
    ``numbers.json``, the figures and ``data/`` into ``out_dir``.

    Parameters
    ----------
    model : VehicleModel
        The assembled vehicle (:func:`railhunt.cli_vehicle.load_model`).
    quick : bool
        Fewer speeds, coarser searches and bisections, shorter branches.
    sections : sequence of str, optional
        A subset of :data:`~railhunt.report.sections.SECTIONS` (default all); unknown names raise
        :class:`~railhunt.errors.RailhuntInputError`; a section that needs another brings it in.
    dt : float, optional
        Fixed step [s] of every run (default: each run's automatic step); ``dt_s`` in numbers.json.
    bands : dict, optional
        Quantity → :class:`railhunt.studies.bands.Band`: a table of the headline numbers with
        their bands, and the bands in numbers.json.
    params_file : path, optional
        The Y25 parameter file the model was built from, named in the header.
    threads : int, optional
        The sections after :data:`FIRST` (which the others read) run side by side on this many
        threads, each on its own copy of the model (default
        :func:`railhunt.solver.threads.default_threads`); each section's runs are the same as
        alone, so its numbers are too. Its wall time is then its own, with the cores shared.
    """
    wanted = report_sections(sections)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    b = Builder(model, out, quick=quick, dt=dt, scheduler=scheduler, progress=progress)
    t0 = time.perf_counter()
    for key in SECTIONS:
        if key in wanted and key in FIRST:
            b.step(key, getattr(b, key))
    b.run_side_by_side([key for key in SECTIONS if key in wanted and key not in FIRST], threads)
    keys = list(SECTIONS)
    b.sections.sort(key=lambda sec: keys.index(sec.key))
    res = ReportResult(out, b.sections, b.numbers, time.perf_counter() - t0, quick=quick,
                       complete=wanted == set(SECTIONS), params_file=params_file, bands=bands)
    failed = [s.title for s in b.sections if s.error]
    res.status = "ok" if not failed else "partial"
    res.message = f"{res.status}: {len(b.sections)} sections in {res.wall_s:.0f} s" + (
        f"; failed: {', '.join(failed)}" if failed else "")
    write_report(res, model, params_file)
    return res
