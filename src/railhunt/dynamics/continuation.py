"""Pseudo-arclength continuation of solution branches in a scalar parameter.

Model-independent: a *problem* is an object with

``m``
    number of unknowns u;
``residual(u, p) -> F`` and ``linearize(u, p) -> lin``
    F (m,) and a linearisation with ``residual``, ``f_u`` (m, m), ``f_p`` (m,) and ``ok``;
``u_scale(period_scale) -> (m,)``, ``f_scale() -> (m,)``, ``parameter_scale``
    typical sizes, so that lengths, steps and residuals are measured in units of the problem;
optionally ``spectrum(lin)``
    the multipliers that decide stability (Floquet multipliers without the trivial one), and
``point_data(u, p, lin) -> dict``
    what to record per point (period, amplitudes, …), and ``diagnose(u, p) -> str``.

:class:`PeriodicBranchProblem` adapts :class:`railhunt.dynamics.periodic.ShootingProblem`.

The method (Keller 1977; Allgower & Georg, "Introduction to Numerical Continuation Methods", 2003,
ch. 2; Seydel 2010, §4): with z = (u, p) scaled, the tangent t solves [F_z; t_prevᵀ] t = e_m+1; the
predictor is z_k + ds·t; the corrector solves F(z) = 0, tᵀ(z − z_k) = ds by Newton's method with the
Jacobian of z_k updated by Broyden's rank-one formula (one flow evaluation per iteration; a fresh
Jacobian when that stalls). Steps grow after easy corrections and are halved after failures.

Special points between two consecutive points:

* fold: the parameter component of the tangent changes sign; located by Newton's method on the
  minimally extended system F = 0, g = 0, where g is the bordered-matrix test function of F_u
  (Govaerts, "Numerical Methods for Bifurcations of Dynamical Equilibria", 2000, §3.2–3.3;
  ∂g/∂z = −wᵀ F_uz v, with F_uz v by differences of the linearisation along v). Also a fold: a
  real multiplier through +1 within a point of where the parameter's steps change sign (a fold of
  cycles is both; Kuznetsov 2004, §5.3), for a branch whose tangents are not to be trusted there
  (measured on the wagon's half-period map, docs/continuation.md: sticking friction states make
  F_z nearly rank-deficient twice over, and the tangent's parameter component stays negative past
  the turn);
* period doubling: a real multiplier crosses −1; torus (Neimark–Sacker): a complex pair crosses the
  unit circle; located by the Illinois regula falsi on the test function along the branch's
  arclength, each trial point corrected onto the branch (Kuznetsov 2004, §10.3).

Folds with a corner. Where a piecewise-smooth model's branch turns at an angle above 90° (a
stick–slip transition entering the orbit), the corrector's hyperplane beyond the last point meets
no solution at any step size. Before giving up at the smallest step the loop looks for the other
leg by Newton's method at a fixed parameter just before the turn, from the last point reflected
through itself (:func:`_jump_across`), and records a fold "passed by a jump".
"""
from __future__ import annotations

import json
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from railhunt.errors import RailhuntInputError, reraise_interrupt
from railhunt.dynamics.periodic import LSTSQ_RCOND

__all__ = ["BranchPoint", "SpecialPoint", "Branch", "continue_branch", "branch_quality", "PeriodicBranchProblem",
           "continue_periodic_orbits", "locate_fold"]

#: Quality of a branch (:func:`branch_quality`): a branch that covers less than this fraction of the
#: requested range (from its start to the end of [p_min, p_max] it heads for) ends with status
#: "warning". Measured: the Kelvin–Voigt wagon's branch from 30 m/s towards 10 m/s covered 0.002 m/s
#: (1e-4 of the range) in 4 orbits and had ended "ok".
MIN_ADVANCE_FRACTION = 0.01
#: Multipliers beyond this modulus are "huge" (:func:`branch_quality`): two neighbouring points
#: whose huge leading multipliers differ by more than :data:`SCATTER_FACTOR` while their parameters
#: are within :data:`SCATTER_PARAMETER_FRACTION` of the requested range are not a resolved
#: spectrum (a smooth map's multipliers change with the orbit, not by a factor between orbits a
#: hair apart): the Kelvin–Voigt wagon's 4 orbits within 0.002 m/s had leading multipliers of 9–35.
HUGE_MULTIPLIER = 5.0
SCATTER_FACTOR = 2.0
SCATTER_PARAMETER_FRACTION = 1e-3
#: Folds that come in a cluster — at least FOLD_CLUSTER of them within FOLD_CLUSTER_FRACTION of the
#: range — are not folds of the branch but its zig-zag across a non-smooth stretch (measured on the
#: Y25 from 30 m/s: 8 folds between 19.00 and 19.11 m/s, the stable cycle going on down to 17.17).
FOLD_CLUSTER = 3
FOLD_CLUSTER_FRACTION = 0.01

#: Largest test function (|μ| − 1 or Re μ + 1) at which regula falsi counts a period doubling or a
#: torus as located; above it the function jumped between multipliers and the estimate
#: interpolated between the two points is kept.
LOCATE_FLOQUET_TOL = 1e-3


@dataclass
class BranchPoint:
    """A converged point of a branch (unknowns unscaled; tangent in scaled coordinates).

    ``stable`` is True only where the multipliers show it (``stability`` "stable", every
    nontrivial |μ| < 1 − the problem's ``stability_tol``); ``n_unstable`` counts those with
    |μ| > 1 + ``stability_tol``. ``stability`` is "stable", "unstable" or "undetermined"
    (:func:`railhunt.dynamics.periodic.stability_class`; by default from ``stable`` and
    ``n_unstable``, "undetermined" where neither shows).
    """

    parameter: float
    u: np.ndarray
    tangent: np.ndarray
    ds: float
    iterations: int
    residual: float
    condition: float
    spectrum: np.ndarray
    stable: bool
    n_unstable: int
    data: dict = field(default_factory=dict)
    stability: str = ""

    def __post_init__(self):
        if not self.stability:
            self.stability = "stable" if self.stable else ("unstable" if self.n_unstable else "undetermined")


#: message of a fold found by a real multiplier through +1 where the parameter turns (:func:`_detect`)
FOLD_BY_TURN = "detected: a real multiplier crosses +1 where the parameter turns"
#: in the message of a fold whose other leg was found at a fixed parameter (:func:`_mark_jump`)
PASSED_BY_A_JUMP = "passed by a jump"


@dataclass
class SpecialPoint:
    """A fold, period doubling, torus or branch point between points ``index`` and ``index + 1``.

    ``located``: True when the point was solved for (bordered Newton or regula falsi) and ``residual``
    is its scaled residual; False when only detected (the parameter is then interpolated).
    """

    kind: str
    index: int
    parameter: float
    u: np.ndarray
    located: bool
    residual: float
    multiplier: complex = complex("nan")
    message: str = ""
    data: dict = field(default_factory=dict)


@dataclass
class Branch:
    """A branch of solutions followed in a parameter.

    Attributes
    ----------
    points : list of BranchPoint
    special : list of SpecialPoint
    status : str
        "ok" (reached the end of the range or the number of points), "warning" (it ended, but its
        points are not to be trusted as they stand: it covered almost none of the requested range,
        or its multipliers are not resolved; the message says which, :func:`branch_quality`),
        "failed" (the corrector failed at the smallest step; the message says where and why),
        "interrupted".
    message : str
    parameter_name, parameter_unit : str
    observables, observable_units : list of str
        Names of the amplitudes in ``data["amplitude"]`` (periodic branches).
    stability_tol : float
        How well the multipliers are resolved [-]: within this of the unit circle a point's
        stability is "undetermined" (:class:`BranchPoint`); NaN where not followed here.
    """

    points: list = field(default_factory=list)
    special: list = field(default_factory=list)
    status: str = "ok"
    message: str = ""
    parameter_name: str = "p"
    parameter_unit: str = "-"
    observables: list = field(default_factory=list)
    observable_units: list = field(default_factory=list)
    wall_s: float = 0.0
    n_runs: int = 0
    base: np.ndarray | None = None
    extra: dict = field(default_factory=dict)
    stability_tol: float = math.nan

    # -- views ------------------------------------------------------------------------------
    @property
    def parameter(self) -> np.ndarray:
        return np.array([pt.parameter for pt in self.points])

    @property
    def stable(self) -> np.ndarray:
        """Which points are shown stable (not the undetermined ones), shape (n,)."""
        return np.array([pt.stable for pt in self.points], dtype=bool)

    @property
    def stability(self) -> np.ndarray:
        """"stable", "unstable" or "undetermined" for every point, shape (n,) (:class:`BranchPoint`)."""
        return np.array([pt.stability for pt in self.points], dtype=str)

    def stability_counts(self) -> dict:
        """How many points are stable, unstable and undetermined: {verdict: count}."""
        from railhunt.dynamics.periodic import STABILITY_CLASSES

        return {k: sum(pt.stability == k for pt in self.points) for k in STABILITY_CLASSES}

    def data(self, key: str) -> np.ndarray:
        return np.array([pt.data[key] for pt in self.points])

    def folds(self) -> list:
        return [s for s in self.special if s.kind == "fold"]

    def drop_isolated_crossings(self) -> int:
        """Remove multiplier crossings that the next point undoes (noise of the multipliers).

        A period doubling, torus or branch point between points k and k + 1 counts only when point
        k + 2 keeps the number of unstable multipliers of point k + 1; so does a fold found by its
        multiplier (:data:`FOLD_BY_TURN`; not one passed by a jump, whose other leg was found at a
        fixed parameter). The crossing back, between k + 1 and k + 2 when point
        k + 1 alone differs from both neighbours, goes too. Other folds and Hopf points stay.
        Returns how many were dropped.
        """
        n = [pt.n_unstable for pt in self.points]

        def isolated(j):            # point j alone differs from both neighbours
            return 0 < j < len(n) - 1 and n[j - 1] == n[j + 1] != n[j]

        keep, n_drop = [], 0
        for s in self.special:
            k = s.index
            by_crossing = (s.kind in ("period_doubling", "torus", "branch_point")
                           or (s.message.startswith(FOLD_BY_TURN) and PASSED_BY_A_JUMP not in s.message))
            if by_crossing and 0 <= k and ((k + 2 < len(n) and n[k + 2] != n[k + 1]) or isolated(k)):
                n_drop += 1
                continue
            keep.append(s)
        self.special = keep
        return n_drop

    def stability_changes(self) -> list:
        """Parameter values where the stability changes along the branch (special points first)."""
        return [s.parameter for s in self.special if s.kind in ("fold", "period_doubling", "torus", "branch_point")]

    # -- output -----------------------------------------------------------------------------
    def to_xarray(self):
        """The branch as an :class:`xarray.Dataset` (dimension ``point``; special points on ``special``)."""
        import xarray as xr

        pn, pu = self.parameter_name, self.parameter_unit
        n = len(self.points)
        # one multiplier column at least: scipy's netCDF3 reader cannot read a 0 × 0 variable (an
        # empty branch, e.g. one whose start failed)
        ns = max((pt.spectrum.size for pt in self.points), default=1)
        mult = np.full((n, ns), np.nan + 0j)
        for k, pt in enumerate(self.points):
            mult[k, :pt.spectrum.size] = pt.spectrum
        ds = xr.Dataset(coords={"point": np.arange(n), "multiplier": np.arange(ns)})
        ds[pn] = ("point", self.parameter, {"units": pu, "long_name": "continuation parameter"})
        ds["stable"] = ("point", self.stable.astype(np.int8),
                        {"long_name": "1 = shown stable (all nontrivial |multipliers| < 1 - stability_tol)"})
        ds["stability"] = ("point", np.array([pt.stability for pt in self.points], dtype=str),
                           {"long_name": "stable, unstable (a |multiplier| > 1 + stability_tol) or undetermined "
                                         "(the largest within stability_tol of the unit circle)"})
        ds["n_unstable"] = ("point", np.array([pt.n_unstable for pt in self.points], dtype=np.int32),
                            {"long_name": "number of multipliers outside the unit circle"})
        ds["multiplier_real"] = (("point", "multiplier"), mult.real, {"units": "1", "long_name": "Floquet multiplier, real part (trivial one removed; by decreasing modulus)"})
        ds["multiplier_imag"] = (("point", "multiplier"), mult.imag, {"units": "1", "long_name": "Floquet multiplier, imaginary part"})
        ds["residual"] = ("point", np.array([pt.residual for pt in self.points]), {"units": "1", "long_name": "scaled max-norm of the residual"})
        ds["iterations"] = ("point", np.array([pt.iterations for pt in self.points], dtype=np.int32))
        ds["condition"] = ("point", np.array([pt.condition for pt in self.points]), {"long_name": "condition number of the scaled Newton matrix"})
        ds["step"] = ("point", np.array([pt.ds for pt in self.points]), {"units": "1", "long_name": "arclength step (scaled)"})
        ds["tangent_parameter"] = ("point", np.array([pt.tangent[-1] for pt in self.points]),
                                   {"units": "1", "long_name": "parameter component of the unit tangent"})
        if n and "period" in self.points[0].data:
            ds["period"] = ("point", self.data("period"), {"units": "s"})
        if n and "amplitude" in self.points[0].data:
            ds = ds.assign_coords(observable=("observable", list(self.observables)))
            ds["amplitude"] = (("point", "observable"), self.data("amplitude"),
                               {"long_name": "max |y| over the orbit", "units": ",".join(self.observable_units)})
            ds["oscillation"] = (("point", "observable"), self.data("oscillation"),
                                 {"long_name": "half the peak-to-peak motion over the orbit", "units": ",".join(self.observable_units)})
            ds["observable_unit"] = ("observable", list(self.observable_units))
        sp = self.special
        ds = ds.assign_coords(special=np.arange(len(sp)))
        ds["special_kind"] = ("special", np.array([s.kind for s in sp], dtype=str))
        ds["special_" + pn] = ("special", np.array([s.parameter for s in sp], dtype=float), {"units": pu})
        ds["special_index"] = ("special", np.array([s.index for s in sp], dtype=np.int32),
                               {"long_name": "between points index and index + 1"})
        ds["special_located"] = ("special", np.array([int(s.located) for s in sp], dtype=np.int8))
        ds["special_residual"] = ("special", np.array([s.residual for s in sp], dtype=float))
        ds["special_multiplier_real"] = ("special", np.array([complex(s.multiplier).real for s in sp], dtype=float))
        ds["special_multiplier_imag"] = ("special", np.array([complex(s.multiplier).imag for s in sp], dtype=float))
        ds["special_period"] = ("special", np.array([s.data.get("period", np.nan) for s in sp], dtype=float), {"units": "s"})
        ds["special_message"] = ("special", np.array([s.message for s in sp], dtype=str))
        ds.attrs.update(status=self.status, message=self.message, parameter=pn, wall_s=float(self.wall_s),
                        n_runs=int(self.n_runs), title="railhunt branch of periodic orbits",
                        stability_tol=float(self.stability_tol),
                        symmetric_orbits=int(bool(self.extra.get("symmetric", False))))
        return ds

    def to_csv(self, path) -> Path:
        """One row per point: parameter, period, stability, amplitudes, the largest |multiplier|."""
        from railhunt.fileio import write_text_atomic

        pn, pu = self.parameter_name, self.parameter_unit
        head = [f"{pn}_{_unit_tag(pu)}", "period_s", "stable", "stability", "n_unstable", "max_abs_multiplier",
                "leading_multiplier_real", "leading_multiplier_imag"]
        head += [f"amplitude_{o}_{u}" for o, u in zip(self.observables, self.observable_units)]
        head += ["residual", "iterations"]
        lines = [",".join(head)]
        for pt in self.points:
            mu = pt.spectrum
            lead = mu[int(np.argmax(np.abs(mu)))] if mu.size and np.all(np.isfinite(mu)) else complex("nan")
            row = [f"{pt.parameter:.10g}", f"{pt.data.get('period', np.nan):.10g}", str(int(pt.stable)),
                   pt.stability, str(pt.n_unstable), f"{abs(lead):.8g}", f"{lead.real:.8g}", f"{lead.imag:.8g}"]
            row += [f"{a:.8g}" for a in np.atleast_1d(pt.data.get("amplitude", []))]
            row += [f"{pt.residual:.3g}", str(pt.iterations)]
            lines.append(",".join(row))
        return write_text_atomic(path, "\n".join(lines) + "\n")

    def special_to_csv(self, path) -> Path:
        from railhunt.fileio import write_text_atomic

        lines = [f"kind,{self.parameter_name}_{_unit_tag(self.parameter_unit)},period_s,located,residual,"
                 "multiplier_real,multiplier_imag,between_points,message"]
        for s in self.special:
            mu = complex(s.multiplier)
            msg = s.message.replace(",", ";")
            lines.append(f"{s.kind},{s.parameter:.10g},{s.data.get('period', np.nan):.10g},{int(s.located)},"
                         f"{s.residual:.3g},{mu.real:.8g},{mu.imag:.8g},{s.index}-{s.index + 1},{msg}")
        return write_text_atomic(path, "\n".join(lines) + "\n")

    def summary(self) -> dict:
        return {"status": self.status, "message": self.message, "n_points": len(self.points),
                "stability": self.stability_counts(),
                "stability_tol": None if not math.isfinite(self.stability_tol) else self.stability_tol,
                "parameter_range": [float(np.min(self.parameter)), float(np.max(self.parameter))] if self.points else None,
                "special_points": [{"kind": s.kind, self.parameter_name: s.parameter, "located": s.located,
                                    "period_s": s.data.get("period"), "message": s.message} for s in self.special],
                "wall_s": self.wall_s, "n_runs": self.n_runs,
                "symmetric_orbits": bool(self.extra.get("symmetric", False)),
                **{k: self.extra[k] for k in ("start", "start_speed", "method", "dt", "tol") if k in self.extra}}

    def plot(self, ax=None, observable: str | None = None, **kwargs):
        """Bifurcation diagram: amplitude versus parameter, stable solid, unstable dashed, folds marked."""
        from railhunt.plots.continuation import plot_branch

        return plot_branch(self, ax=ax, observable=observable, **kwargs)

    # -- checkpoint -------------------------------------------------------------------------
    def save_checkpoint(self, path, signature: str) -> Path:
        """Write everything needed to resume (atomically, ``.npz``)."""
        from railhunt.fileio import atomic_path

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        n = len(self.points)
        ns = max((pt.spectrum.size for pt in self.points), default=0)
        spec = np.full((n, ns), np.nan + 0j)
        for k, pt in enumerate(self.points):
            spec[k, :pt.spectrum.size] = pt.spectrum
        keys = sorted(self.points[0].data) if n else []
        arrays = {f"data_{k}": np.array([np.asarray(pt.data[k], dtype=float) for pt in self.points]) for k in keys}
        meta = dict(status=self.status, message=self.message, parameter_name=self.parameter_name,
                    parameter_unit=self.parameter_unit, observables=self.observables,
                    observable_units=self.observable_units, wall_s=self.wall_s, n_runs=self.n_runs,
                    data_keys=keys, special=[_special_json(s) for s in self.special], extra=self.extra,
                    stability_tol=self.stability_tol)
        with atomic_path(path, ".tmp.npz") as tmp:
            np.savez(tmp, signature=np.array(signature), meta=np.array(json.dumps(meta)),
                     parameter=self.parameter, u=np.array([pt.u for pt in self.points]),
                     tangent=np.array([pt.tangent for pt in self.points]),
                     ds=np.array([pt.ds for pt in self.points]),
                     iterations=np.array([pt.iterations for pt in self.points]),
                     residual=np.array([pt.residual for pt in self.points]),
                     condition=np.array([pt.condition for pt in self.points]),
                     spectrum=spec, spectrum_size=np.array([pt.spectrum.size for pt in self.points]),
                     stable=self.stable, n_unstable=np.array([pt.n_unstable for pt in self.points]),
                     stability=np.array([pt.stability for pt in self.points], dtype=str),
                     base=np.zeros(0) if self.base is None else self.base, **arrays)
        return path

    @classmethod
    def load_checkpoint(cls, path, signature: str | None = None):
        """The branch saved by :meth:`save_checkpoint`, or None if absent, unreadable or for other inputs."""
        path = Path(path)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                if signature is not None and str(z["signature"]) != signature:
                    return None
                meta = json.loads(str(z["meta"]))
                br = cls(parameter_name=meta["parameter_name"], parameter_unit=meta["parameter_unit"],
                         status=meta["status"], message=meta["message"], observables=meta["observables"],
                         observable_units=meta["observable_units"], wall_s=meta["wall_s"], n_runs=meta["n_runs"])
                br.base = z["base"].copy() if z["base"].size else None
                br.extra = meta.get("extra", {})
                br.stability_tol = float(meta.get("stability_tol", math.nan))
                data = {k: z[f"data_{k}"] for k in meta["data_keys"]}
                # a checkpoint written before the verdicts were kept: its "stable" meant only "no
                # multiplier shown outside", so those points are not shown stable
                verdicts = (z["stability"] if "stability" in z.files else
                            np.where(z["n_unstable"] > 0, "unstable", "undetermined"))
                for k in range(z["parameter"].size):
                    spec = z["spectrum"][k, :int(z["spectrum_size"][k])].copy()
                    br.points.append(BranchPoint(float(z["parameter"][k]), z["u"][k].copy(), z["tangent"][k].copy(),
                                                 float(z["ds"][k]), int(z["iterations"][k]), float(z["residual"][k]),
                                                 float(z["condition"][k]), spec, str(verdicts[k]) == "stable",
                                                 int(z["n_unstable"][k]),
                                                 {key: (v[k].copy() if v[k].ndim else float(v[k])) for key, v in data.items()},
                                                 str(verdicts[k])))
                br.special = [_special_from_json(s) for s in meta["special"]]
                return br
        except (OSError, KeyError, ValueError):
            return None


def _unit_tag(unit: str) -> str:
    """A unit as part of a CSV column name: "m/s" → "m_s", "N s/m" → "N_s_m"."""
    return re.sub(r"[^0-9A-Za-z]+", "_", unit).strip("_") or "1"


def _special_json(s: SpecialPoint) -> dict:
    mu = complex(s.multiplier)
    return dict(kind=s.kind, index=s.index, parameter=s.parameter, u=np.asarray(s.u).tolist(), located=s.located,
                residual=s.residual, multiplier=[mu.real, mu.imag], message=s.message,
                data={k: (np.asarray(v).tolist()) for k, v in s.data.items()})


def _special_from_json(d: dict) -> SpecialPoint:
    return SpecialPoint(d["kind"], d["index"], d["parameter"], np.array(d["u"]), d["located"], d["residual"],
                        complex(*d["multiplier"]), d["message"], {k: (np.array(v) if isinstance(v, list) else v)
                                                                   for k, v in d["data"].items()})


# ---------------------------------------------------------------------------------------------
# scaled linear algebra
# ---------------------------------------------------------------------------------------------
class _Scaled:
    """z̃ = (u/su, p/sp), F̃ = F/sf around a problem."""

    def __init__(self, problem, period_scale):
        self.pb = problem
        self.su = np.asarray(problem.u_scale(period_scale), dtype=float)
        self.sf = np.asarray(problem.f_scale(), dtype=float)
        self.sp = float(problem.parameter_scale)
        # the problem's least-squares cut-off (ShootingProblem.lstsq_rcond), else the default
        self.rcond = float(getattr(problem, "lstsq_rcond", LSTSQ_RCOND))

    def z(self, u, p):
        return np.concatenate([np.asarray(u) / self.su, [p / self.sp]])

    def up(self, z):
        return z[:-1] * self.su, float(z[-1] * self.sp)

    def residual(self, z):
        u, p = self.up(z)
        return self.pb.residual(u, p) / self.sf

    def linearize(self, z):
        u, p = self.up(z)
        lin = self.pb.linearize(u, p)
        fz = np.hstack([lin.f_u * self.su[None, :], (lin.f_p * self.sp)[:, None]]) / self.sf[:, None]
        return lin, lin.residual / self.sf, fz


def _lstsq(a, b, rcond: float = LSTSQ_RCOND):
    x, *_ = np.linalg.lstsq(a, b, rcond=rcond)
    return x


def _cond(a):
    s = np.linalg.svd(a, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


def _tangent(fz, t_prev, rcond: float = LSTSQ_RCOND):
    a = np.vstack([fz, t_prev[None, :]])
    b = np.zeros(a.shape[0])
    b[-1] = 1.0
    t = _lstsq(a, b, rcond)
    t /= np.linalg.norm(t)
    return t if t @ t_prev >= 0 else -t


def _null_tangent(fz, direction):
    _, _, vt = np.linalg.svd(fz)
    t = vt[-1]
    if t[-1] * direction < 0 or (t[-1] == 0 and direction < 0):
        t = -t
    return t / np.linalg.norm(t)


@dataclass
class _Correction:
    z: np.ndarray
    ok: bool
    iterations: int
    residual: float
    fresh_jacobians: int
    message: str = ""


def _correct(sc: _Scaled, z_base, t, sigma, fz_base, *, tol, max_iter=12, broyden_iter=6):
    """Solve F̃(z) = 0, tᵀ(z − z_base) = σ from the predictor z_base + σ t.

    Broyden–Newton (``broyden_iter`` > 0: rank-one updates of the last Jacobian, a fresh one when
    the residual stalls), Newton's method with a fresh Jacobian every iteration
    (``broyden_iter`` = 0), whose steps are halved while they raise the residual, or the chord
    method (``broyden_iter`` < 0: the Jacobian of the base point throughout, a fresh one only when
    the residual stops falling).
    """
    if broyden_iter == 0:
        return _correct_newton(sc, z_base, t, sigma, tol=tol, max_iter=max_iter)
    if broyden_iter < 0:
        return _correct_chord(sc, z_base, t, sigma, fz_base, tol=tol, max_iter=max_iter)
    z = z_base + sigma * t
    a = np.vstack([fz_base, t[None, :]])
    n_fresh = 0
    g = np.concatenate([sc.residual(z), [t @ (z - z_base) - sigma]])
    since_fresh = 0
    best = math.inf
    for it in range(1, max_iter + 1):
        rn = float(np.max(np.abs(g[:-1]))) if np.all(np.isfinite(g)) else math.inf
        if rn < tol:
            return _Correction(z, True, it - 1, rn, n_fresh)
        if not np.isfinite(rn):
            return _Correction(z, False, it, rn, n_fresh, "non-finite residual (an integration stopped)")
        if since_fresh >= broyden_iter or (rn > 0.9 * best and it > 2 and since_fresh > 0):
            lin, f, fz = sc.linearize(z)
            if not lin.ok:
                return _Correction(z, False, it, rn, n_fresh, "an integration stopped in the linearisation")
            a = np.vstack([fz, t[None, :]])
            g = np.concatenate([f, [t @ (z - z_base) - sigma]])
            n_fresh += 1
            since_fresh = 0
        best = min(best, rn)
        dz = _lstsq(a, -g, sc.rcond)
        z_new = z + dz
        g_new = np.concatenate([sc.residual(z_new), [t @ (z_new - z_base) - sigma]])
        if not np.all(np.isfinite(g_new)):
            return _Correction(z, False, it, rn, n_fresh, "non-finite residual (an integration stopped)")
        a = a + np.outer(g_new - g - a @ dz, dz) / (dz @ dz)      # Broyden's good update
        z, g = z_new, g_new
        since_fresh += 1
        if rn > 1e6 * max(best, tol):
            break
    rn = float(np.max(np.abs(g[:-1])))
    if rn < tol:
        return _Correction(z, True, max_iter, rn, n_fresh)
    return _Correction(z, False, max_iter, rn, n_fresh, f"corrector did not converge: residual {rn:.3g}")


def _correct_chord(sc: _Scaled, z_base, t, sigma, fz_base, *, tol, max_iter, max_halvings=3):
    """Chord iterations: one flow evaluation each. On a piecewise-smooth map the local derivative
    is no better than the base point's (Newton converges linearly too), so reusing it is cheaper;
    measured on the wagon: 0.69 → 5e-5 in 9 chord iterations (0.1 s) against 8 Newton iterations
    (650 runs) for the same 0.5 m/s step. A step whose residual is not finite (its run stopped, e.g.
    a trial orbit that derails) or more than 4 times the last one is halved, up to
    ``max_halvings`` times (measured on the wagon: a chord step now and then sends a wheelset off
    its table, and the branch stopped there at the smallest arclength step)."""
    z = z_base + sigma * t
    a = np.vstack([fz_base, t[None, :]])
    n_fresh = 0
    hist = []
    f = sc.residual(z)
    for it in range(1, max_iter + 1):
        if not np.all(np.isfinite(f)):
            return _Correction(z, False, it, math.inf, n_fresh, "non-finite residual (an integration stopped)")
        rn = float(np.max(np.abs(f)))
        if rn < tol:
            return _Correction(z, True, it - 1, rn, n_fresh)
        hist.append(rn)
        if len(hist) > 4 and rn > 0.8 * hist[-4]:
            if n_fresh >= 2 or rn > 1e3 * hist[0]:
                break
            lin, f, fz = sc.linearize(z)            # stalled: a fresh Jacobian here
            if not lin.ok:
                return _Correction(z, False, it, rn, n_fresh, "an integration stopped in the linearisation")
            a = np.vstack([fz, t[None, :]])
            n_fresh += 1
            hist = [rn]
        g = np.concatenate([f, [t @ (z - z_base) - sigma]])
        dz = _lstsq(a, -g, sc.rcond)
        for _ in range(max_halvings + 1):
            f_new = sc.residual(z + dz)
            if np.all(np.isfinite(f_new)) and float(np.max(np.abs(f_new))) <= 4.0 * rn:
                break
            dz = 0.5 * dz
        z, f = z + dz, f_new
    return _Correction(z, False, max_iter, rn, n_fresh, f"corrector did not converge: residual {rn:.3g}")


def _correct_newton(sc: _Scaled, z_base, t, sigma, *, tol, max_iter):
    z = z_base + sigma * t
    n_fresh = 0
    rn = math.inf
    for it in range(1, max_iter + 1):
        lin, f, fz = sc.linearize(z)
        n_fresh += 1
        if not lin.ok:
            return _Correction(z, False, it, rn, n_fresh, "an integration stopped in the linearisation")
        g = np.concatenate([f, [t @ (z - z_base) - sigma]])
        rn = float(np.max(np.abs(f)))
        if rn < tol:
            return _Correction(z, True, it - 1, rn, n_fresh)
        dz = _lstsq(np.vstack([fz, t[None, :]]), -g, sc.rcond)
        lam = 1.0
        for _ in range(4):
            z_new = z + lam * dz
            r_new = sc.residual(z_new)
            rn_new = float(np.max(np.abs(r_new))) if np.all(np.isfinite(r_new)) else math.inf
            if rn_new < rn:
                break
            lam *= 0.5
        z = z_new
        if rn_new < tol:
            return _Correction(z, True, it, rn_new, n_fresh)
    return _Correction(z, False, max_iter, rn, n_fresh, f"corrector did not converge: residual {rn:.3g}")


# ---------------------------------------------------------------------------------------------
# special points
# ---------------------------------------------------------------------------------------------
#: locate_fold gives up when its residual, above the tolerance, falls by less than this factor twice in a row
SLOW_FOLD_RATIO = 0.5


def locate_fold(problem, u, p, *, period_scale: float = 1.0, tol: float = 1e-9, max_iter: int = 15,
                eps: float = 1e-4):
    """A fold of the branch F(u, p) = 0 near (u, p), by Newton's method on the bordered system.

    Parameters
    ----------
    problem
        A continuation problem (module docstring).
    u, p
        A point on the branch near the fold.
    period_scale : float
        Scale of the last unknown (periodic problems: the period) [s].
    tol : float
        Convergence: scaled residual and Newton step below ``tol``.
    eps : float
        Scaled step of the difference of linearisations along the null vector.

    Returns
    -------
    (u, p, ok, residual, message)

    Notes
    -----
    g(z) from [[F_u, b], [cᵀ, 0]] [v; g] = [0; 1] vanishes where F_u is singular (b, c: the left and
    right singular vectors of the smallest singular value at the start); with w from the transposed
    system, ∂g/∂z = −wᵀ (F_z(z + ε v̂) − F_z(z)) ‖v‖/ε (Govaerts 2000, §3.3). Newton's method on
    (F, g) converges quadratically when the linearisation is smooth; where the residual, above
    ``tol``, falls by less than :data:`SLOW_FOLD_RATIO` in two iterations in a row it is not, and
    the solve stops (not converged).
    """
    sc = _Scaled(problem, period_scale)
    z = sc.z(u, p)
    m = problem.m
    lin, f, fz = sc.linearize(z)
    if not lin.ok:
        return u, p, False, math.inf, "linearisation failed at the start"
    uu, _, vt = np.linalg.svd(fz[:, :m])
    b, c = uu[:, -1], vt[-1]
    e = np.zeros(m + 1)
    e[-1] = 1.0
    rn = math.inf
    slow, prev = 0, math.inf
    for it in range(1, max_iter + 1):
        bord = np.zeros((m + 1, m + 1))
        bord[:m, :m] = fz[:, :m]
        bord[:m, m] = b
        bord[m, :m] = c
        try:
            vg = np.linalg.solve(bord, e)
            wg = np.linalg.solve(bord.T, e)
        except np.linalg.LinAlgError:
            return (*sc.up(z), False, rn, "bordered matrix singular")
        v, g, w = vg[:m], vg[m], wg[:m]
        nv = np.linalg.norm(v)
        vhat = np.concatenate([v / nv, [0.0]])
        lin2, _, fz2 = sc.linearize(z + eps * vhat)
        if not lin2.ok:
            return (*sc.up(z), False, rn, "linearisation failed along the null vector")
        grad_g = -(w @ (fz2 - fz)) * nv / eps
        jac = np.vstack([fz, grad_g[None, :]])
        dz = _lstsq(jac, -np.concatenate([f, [g]]), sc.rcond)
        z = z + dz
        lin, f, fz = sc.linearize(z)
        if not lin.ok:
            return (*sc.up(z), False, rn, "linearisation failed")
        rn = float(np.max(np.abs(f)))
        if rn < tol and float(np.max(np.abs(dz))) < tol * max(1.0, float(np.max(np.abs(z)))) * 1e3:
            uu_, pp_ = sc.up(z)
            return uu_, pp_, True, rn, f"bordered Newton converged in {it} iterations"
        slow = slow + 1 if (rn >= tol and rn > SLOW_FOLD_RATIO * prev) else 0
        prev = rn
        if slow >= 2:
            # Newton's residual falls quadratically where the linearisation is smooth (and to a
            # quarter per iteration at a degenerate fold, as at a Hopf end); two iterations that
            # do not halve it say it is not smooth. Each iteration costs two linearisations:
            # measured on the Y25 wagon's branch, 21 and 31 linearisations for its two folds
            # (200 s of 800), and neither solve converged
            return (*sc.up(z), False, rn, f"bordered Newton stalls (residual {rn:.3g} after {it} iterations, not "
                                          f"halving: the linearisation is not smooth there)")
    return (*sc.up(z), False, rn, f"bordered Newton did not converge in {max_iter} iterations (residual {rn:.3g})")


def _illinois(fun, a, fa, b, fb, xtol, max_iter=40):
    """Root of fun in [a, b] (fa·fb < 0) by the Illinois variant of regula falsi."""
    side = 0
    x, fx = a, fa
    for _ in range(max_iter):
        x = (a * fb - b * fa) / (fb - fa)
        fx = fun(x)
        if not np.isfinite(fx):
            return x, fx, False
        if abs(b - a) < xtol or fx == 0.0:
            return x, fx, True
        if fx * fb < 0:
            a, fa = b, fb
            b, fb = x, fx
            side = 0
        else:
            b, fb = x, fx
            if side == 1:
                fa *= 0.5
            side = 1
            if abs(b - a) < xtol:
                return x, fx, True
    return x, fx, abs(b - a) < 10 * xtol


def _match(prev, new):
    from railhunt.dynamics.linear import track_eigenvalues

    if prev.size != new.size or prev.size == 0 or not (np.all(np.isfinite(prev)) and np.all(np.isfinite(new))):
        return new
    return track_eigenvalues([prev, new])[1]


def _stability_tol(problem) -> float:
    """How far outside the unit circle a multiplier of ``problem`` must lie to count as outside."""
    return float(getattr(problem, "stability_tol", 1e-6))


def _same_kind(mu, kind: str) -> np.ndarray:
    """Which multipliers could be the one of a crossing of this kind: complex for a torus, real
    and negative for a period doubling, real and positive for a branch point."""
    real = np.abs(mu.imag) <= 1e-6 * np.maximum(np.abs(mu), 1e-300)
    if kind == "torus":
        return ~real
    return real & ((mu.real < 0) if kind == "period_doubling" else (mu.real > 0))


def _classify(mu_a, mu_b, tol: float = 0.0):
    """Kinds of the unit-circle crossings between two matched multiplier sets: [(kind, j), ...].

    A multiplier crosses when it is outside the circle by more than ``tol`` on one side and not on
    the other: the crossings are those of the count of unstable multipliers (the problem's
    ``stability_tol``). Measured on the Y25 wagon's small cycle: 30 multipliers of sticking
    friction states lie at 1 ± 1e-9, and a test on |μ| − 1 alone took their rounding for ~20
    branch points along a branch of 30 orbits.
    """
    out = []
    done = set()
    for j in range(mu_a.size):
        if j in done:
            continue
        if (abs(mu_a[j]) > 1.0 + tol) != (abs(mu_b[j]) > 1.0 + tol):
            complex_pair = min(abs(mu_a[j].imag), abs(mu_b[j].imag)) > 1e-6 * max(abs(mu_a[j]), 1e-300)
            if complex_pair:
                kind = "torus"
                # its conjugate crosses too: report the pair once
                conj = int(np.argmin(np.abs(mu_b - np.conj(mu_b[j]))))
                done.add(conj)
            elif mu_a[j].real < 0:
                kind = "period_doubling"
            else:
                kind = "branch_point"
            out.append((kind, j))
    return out


# ---------------------------------------------------------------------------------------------
# the continuation loop
# ---------------------------------------------------------------------------------------------
def continue_branch(problem, u0, p0, *, direction: int = -1, tangent=None, ds: float = 0.05,
                    ds_min: float = 1e-5, ds_max: float = 0.5, p_min: float = -math.inf,
                    p_max: float = math.inf, max_points: int = 100, tol: float = 1e-8,
                    period_scale: float | None = None, max_turn_deg: float = 30.0, locate: bool = True,
                    branch: Branch | None = None, on_point: Callable | None = None,
                    progress: Callable | None = None, first_special: SpecialPoint | None = None,
                    predictor: str = "tangent", max_corrector: int = 12, broyden_iter: int = 6,
                    fast_iter: int = 4, slow_iter: int = 7, locate_floquet: bool = True,
                    jump_corners: bool | str = True, retry_problem=None, attractor_start: bool = False) -> Branch:
    """Follow the branch through (u0, p0) by pseudo-arclength continuation.

    Parameters
    ----------
    problem
        A continuation problem (module docstring).
    u0, p0
        A solution (or a close guess, corrected first at fixed p0 when no ``tangent`` is given).
    direction : {1, -1}
        Initial direction of the parameter (ignored when ``tangent`` is given).
    tangent : ndarray (m + 1,), optional
        Initial tangent in scaled coordinates (e.g. from a Hopf point); then (u0, p0) is the base
        point and the first point is corrected at arclength ``ds`` from it.
    ds, ds_min, ds_max : float
        First, smallest and largest arclength step (scaled) [-].
    p_min, p_max : float
        The branch stops when the parameter leaves [p_min, p_max].
    max_points : int
        Points of the branch (including restored ones).
    tol : float
        Corrector tolerance on the scaled residual [-].
    period_scale : float, optional
        Scale of the last unknown (the period of periodic problems); default |u0[-1]|.
    max_turn_deg : float
        A step whose tangent turns by more than this is retried with half the step.
    locate : bool
        Locate folds, period doublings and tori (else only detect them).
    locate_floquet : bool
        Locate period doublings and tori too (each trial point of the regula falsi is a corrector
        solve and a linearisation; on a model whose multipliers are noisy, detecting is enough).
    branch : Branch, optional
        A branch restored from a checkpoint: continuation resumes from its last point.
    on_point : callable, optional
        ``on_point(branch)`` after every new point (e.g. to save a checkpoint).
    progress : callable, optional
        ``progress(dict)`` with the current parameter, step, residual and number of points.
    first_special : SpecialPoint, optional
        Recorded first (e.g. the Hopf point the branch starts from).
    predictor : {"tangent", "secant"}
        Direction of the next step: the tangent from the linearisation (default), or the secant
        through the last two points (robust when the linearisation is noisy, as for a non-smooth
        model: the tangent of a nearly singular, inexact Jacobian jumps). The fold test then uses
        the parameter component of the secant. With the secant, the first step from a start point
        without ``tangent`` is a step in the parameter alone.
    max_corrector : int
        Corrector iterations per step.
    broyden_iter : int
        Broyden updates before a fresh Jacobian in the corrector; 0: Newton's method with a fresh
        Jacobian every iteration (costlier per iteration, more robust for non-smooth models);
        negative: the chord method (the last point's Jacobian, refreshed only when stalling).
    fast_iter, slow_iter : int
        The step grows by 1.5 after a correction in at most ``fast_iter`` iterations and shrinks
        by 0.7 after more than ``slow_iter`` (Newton converges only linearly on a piecewise-smooth
        flow map: give it more).
    jump_corners : bool
        Where the corrector fails at the smallest step, look for the branch's other leg at a fixed
        parameter just before the turn before giving up (:func:`_jump_across`): a fold with a corner, as
        a stick–slip transition makes one, cannot be turned by pseudo-arclength steps of any size.
        A leg found so is recorded as a fold "passed by a jump"; the next failure right after a
        jump ends the branch (it would jump back). ``"unstable"``: only where the last point is
        unstable; at a stable one (an attractor) the branch ends there with status "failed", and
        the caller can follow the attractor by simulation instead (a corner of a stable branch of
        a non-smooth system need not be a fold).
    retry_problem : optional
        A problem with the same unknowns whose roots include this one's (the whole period of a
        symmetric shooting problem, :meth:`ShootingProblem.whole_period`): a step whose corrector
        fails is corrected on it from the same predictor, then on this problem from there, before
        the step is halved.
    attractor_start : bool
        The start point is an attractor (a cycle a simulation settled on): its multipliers must then
        lie inside the unit circle, and a start with multipliers outside it ends the branch with
        status "warning" (:func:`branch_quality`).

    Returns
    -------
    Branch
    """
    if predictor not in ("tangent", "secant"):
        raise RailhuntInputError(f"predictor must be 'tangent' or 'secant', got {predictor!r}")
    wall0 = time.perf_counter()
    period_scale = float(period_scale if period_scale is not None else max(abs(float(u0[-1])), 1e-12))
    sc = _Scaled(problem, period_scale)
    spectrum = getattr(problem, "spectrum", None)
    point_data = getattr(problem, "point_data", None)
    retry = None if retry_problem is None else _Retry(_Scaled(retry_problem, period_scale))

    def n_runs():
        return getattr(problem, "n_runs", 0) + (retry.runs() if retry else 0)

    n_runs0 = n_runs()
    cos_turn = math.cos(math.radians(max_turn_deg))
    stab_tol = _stability_tol(problem)

    def n_unstable(mu):
        return int(np.sum(np.abs(mu) > 1.0 + stab_tol)) if mu.size else 0

    def make_point(z, t, ds_used, it, res, lin, fz):
        from railhunt.dynamics.periodic import stability_class

        u, p = sc.up(z)
        mu = spectrum(lin) if spectrum else np.zeros(0)
        n_unst = n_unstable(mu)
        verdict = stability_class(mu, stab_tol)
        data = point_data(u, p, lin) if point_data else {}
        return BranchPoint(p, u, t, ds_used, it, res, _cond(np.vstack([fz, t[None, :]])), mu, verdict == "stable",
                           n_unst, data, verdict)

    param_step = False          # the first step is one in the parameter alone (its secant may turn)
    resumed = branch is not None and bool(branch.points)
    branch = branch if branch is not None else Branch()
    branch.stability_tol = stab_tol         # the points' verdicts are made at it (make_point)
    if resumed:
        last = branch.points[-1]
        z = sc.z(last.u, last.parameter)
        lin, f, fz = sc.linearize(z)
        t = last.tangent
        ds = last.ds
        prev_wall = branch.wall_s
    else:
        prev_wall = 0.0
        if first_special is not None:
            branch.special.append(first_special)
        z = sc.z(u0, p0)
        if tangent is None:
            # correct at fixed p first (Newton, p frozen)
            for it in range(30):
                lin, f, fz = sc.linearize(z)
                rn = float(np.max(np.abs(f))) if lin.ok else math.inf
                if rn < tol:
                    break
                if not lin.ok:
                    break
                z[:-1] += _lstsq(fz[:, :-1], -f, sc.rcond)
            if not (lin.ok and rn < tol):
                branch.status = "failed"
                branch.message = (f"failed: the start point does not converge at {problem.parameter_name} = {p0:.6g}: "
                                  f"residual {rn:.3g}" + _diagnosis(problem, sc, z))
                return branch
            param_step = predictor == "secant"
            if param_step:
                # a secant needs two points: the first step is one in the parameter alone (the null
                # vector of a noisy Jacobian may point anywhere in the states)
                t = np.zeros(z.size)
                t[-1] = 1.0 if direction >= 0 else -1.0
            else:
                t = _null_tangent(fz, direction)
            branch.points.append(make_point(z, t, 0.0, it, rn, lin, fz))
        else:
            lin, f, fz = sc.linearize(z)
            t = np.asarray(tangent, dtype=float) / np.linalg.norm(tangent)
            cor = _correct(sc, z, t, ds, fz, tol=tol, max_iter=max_corrector, broyden_iter=broyden_iter)
            if not cor.ok:
                branch.status = "failed"
                branch.message = "failed: no orbit at the first step from the start point: " + cor.message
                return branch
            z = cor.z
            lin, f, fz = sc.linearize(z)
            t = _tangent(fz, t, sc.rcond)
            branch.points.append(make_point(z, t, ds, cor.iterations, cor.residual, lin, fz))
        if on_point:
            on_point(branch)
    branch.parameter_name = getattr(problem, "parameter_name", "p")
    branch.parameter_unit = getattr(problem, "parameter_unit", "-")
    branch.observables = list(getattr(problem, "obs_names", []))
    branch.observable_units = list(getattr(problem, "obs_units", []))
    branch.base = getattr(problem, "base", None)
    status, message = "ok", f"reached {max_points} points"
    jumped_at = -1              # index of the last point reached by a jump across a fold
    while len(branch.points) < max_points:
        p_now = sc.up(z)[1]
        if progress:
            progress({"parameter": p_now, "step": ds, "residual": branch.points[-1].residual,
                      "points": len(branch.points)})
        cor = _correct(sc, z, t, ds, fz, tol=tol, max_iter=max_corrector, broyden_iter=broyden_iter)
        if not cor.ok and retry is not None:
            cor = retry.correct(sc, z, t, ds, fz, cor, tol=tol, max_iter=max_corrector, broyden_iter=broyden_iter)
        accepted = False
        why = cor.message
        if cor.ok:
            lin_n, f_n, fz_n = sc.linearize(cor.z)
            if lin_n.ok:
                if predictor == "secant":
                    t_n = (cor.z - z) / np.linalg.norm(cor.z - z)
                else:
                    t_n = _tangent(fz_n, t, sc.rcond)
                if (t_n @ t >= cos_turn or ds <= ds_min or (param_step and len(branch.points) == 1)
                        or jumped_at == len(branch.points) - 1):
                    accepted = True
                else:
                    why = f"the tangent turned by {math.degrees(math.acos(min(1.0, max(-1.0, t_n @ t)))):.0f}°"
            else:
                why = f"an integration stopped in the linearisation (run perturbed in {lin_n.failed_column or 'the parameter'})"
        if not accepted:
            # the smallest step is tried once before giving up: there a converged point is taken
            # even if the tangent turned (a corner of a piecewise-smooth branch)
            ds = max(0.5 * ds, ds_min) if ds > ds_min else 0.5 * ds
            if ds < ds_min:
                jumped = None
                try_jump = (bool(jump_corners) and len(branch.points) >= 2 and jumped_at != len(branch.points) - 1
                            and (jump_corners != "unstable" or branch.points[-1].n_unstable > 0))
                if try_jump:
                    a = branch.points[-2]
                    n_b = branch.points[-1].n_unstable
                    other = (lambda lin_j: n_unstable(spectrum(lin_j)) != n_b) if spectrum else None
                    jumped = _jump_across(sc, sc.z(a.u, a.parameter), z, tol=tol, other_leg=other)
                if jumped is None:
                    status = "failed"
                    tried = " (no other leg found by a jump)" if try_jump else ""
                    message = (f"failed: the corrector did not converge beyond {problem.parameter_name} = {p_now:.6g} "
                               f"{branch.parameter_unit} at the smallest step ({why}; "
                               f"condition number {branch.points[-1].condition:.3g}){tried}" + _diagnosis(problem, sc, z))
                    break
                cor, lin_n, f_n, fz_n = jumped
                # the next step is one in the parameter alone, along the new leg: at a sharp turn the
                # chord from the last point to the other leg runs across between the legs
                t_n = np.zeros(z.size)
                t_n[-1] = 1.0 if cor.z[-1] > z[-1] else -1.0
                if predictor != "secant":
                    t_n = _tangent(fz_n, t_n, sc.rcond)
                jumped_at = len(branch.points)
                ds = max(ds_min, min(float(np.linalg.norm(cor.z - z)), ds_max))
            else:
                continue
        ds_used = ds
        pt = make_point(cor.z, t_n, ds_used, cor.iterations, cor.residual, lin_n, fz_n)
        prev = branch.points[-1]
        if prev.spectrum.size and pt.spectrum.size:
            pt.spectrum = _match(prev.spectrum, pt.spectrum)
        z_prev, t_prev, fz_prev = z, t, fz
        z, t, fz = cor.z, t_n, fz_n
        branch.points.append(pt)
        k = len(branch.points) - 2
        sc.broyden_iter = broyden_iter
        end = _detect(problem, sc, branch, k, z_prev, t_prev, fz_prev, ds_used, tol, locate, period_scale,
                      locate_floquet)
        if jumped_at == k + 1:
            _mark_jump(branch, k, p_now)
        # step control: fast corrections allow a longer step
        elif cor.iterations <= fast_iter:
            ds = min(ds * 1.5, ds_max)
        elif cor.iterations > slow_iter:
            ds = max(ds * 0.7, ds_min)
        branch.wall_s = prev_wall + time.perf_counter() - wall0
        branch.n_runs = n_runs() - n_runs0
        if on_point:
            on_point(branch)
        if end == "hopf":
            message = f"the orbits end at a Hopf point, {branch.special[-1].parameter:.6g} {branch.parameter_unit}"
            break
        if not (p_min <= pt.parameter <= p_max):
            status = "ok"
            message = f"left the range [{p_min:g}, {p_max:g}] {branch.parameter_unit} at {pt.parameter:.6g}"
            break
    branch.status = status
    n_f = len(branch.folds())
    if retry is not None and retry.rescued:
        message += (f"; {retry.rescued} step(s) converged on the whole period after the half-period map's "
                    f"corrector failed")
    if status == "ok":
        branch.message = f"ok: {len(branch.points)} points, {n_f} fold(s); {message}"
    else:
        branch.message = message
    left_range = status == "ok" and message.startswith("left the range")
    heading = direction if tangent is None else 0       # a given tangent sets its own direction
    doubts = branch_quality(branch, p0=float(branch.points[0].parameter), direction=heading, p_min=p_min,
                            p_max=p_max, attractor_start=attractor_start, left_range=left_range,
                            stability_tol=stab_tol)
    if doubts:
        if branch.status == "ok":
            branch.status = "warning"
            branch.message = "warning: " + branch.message[len("ok: "):]
        branch.message += "; " + "; ".join(doubts)
    branch.wall_s = prev_wall + time.perf_counter() - wall0
    branch.n_runs = n_runs() - n_runs0
    if on_point:
        on_point(branch)
    return branch


def branch_quality(branch: Branch, *, p0: float, direction: int, p_min: float, p_max: float,
                   attractor_start: bool = False, left_range: bool = False, stability_tol: float = 0.0) -> list:
    """Reasons not to trust a finished branch as it stands (empty when there are none).

    * it covers less than :data:`MIN_ADVANCE_FRACTION` of the requested range (from ``p0`` to the
      end of [p_min, p_max] in ``direction``, 0: the direction of its first step; not checked when
      the range is unbounded there or the branch left it);
    * ``attractor_start``: the start, converged from a motion a simulation settled on, has
      multipliers outside the unit circle (by more than ``stability_tol``): an attractor cannot be
      unstable, so either the map's linearisation is wrong (e.g. a fixed-step map of a force that
      jumps: measured on Van der Pol against a Kelvin–Voigt stop, a settled, stable cycle with a
      multiplier of 9 at every difference step from 1e-8 to 1e-4) or the settled motion was not
      this cycle;
    * neighbouring points with huge leading multipliers (> :data:`HUGE_MULTIPLIER`) that differ by
      more than :data:`SCATTER_FACTOR` within :data:`SCATTER_PARAMETER_FRACTION` of the range.

    * at least :data:`FOLD_CLUSTER` folds within :data:`FOLD_CLUSTER_FRACTION` of the range.

    (The corrector's residuals alone do not tell a noise floor: a chord iteration converging
    linearly also stops just below its tolerance.)
    """
    pts = branch.points
    out = []
    if not pts:
        return out
    par = np.array([pt.parameter for pt in pts])
    if direction == 0:
        direction = 1 if par.size < 2 or par[1] >= par[0] else -1
    end = p_max if direction > 0 else p_min
    span = abs(end - p0) if math.isfinite(end) else math.nan
    covered = float(np.max(np.abs(par - p0)))
    if not left_range and math.isfinite(span) and span > 0 and covered < MIN_ADVANCE_FRACTION * span:
        unit = f" {branch.parameter_unit}" if branch.parameter_unit not in ("", "-") else ""
        out.append(f"the branch covers {covered:.3g}{unit} of the {span:.3g}{unit} requested "
                   f"({100 * covered / span:.2g} %, less than {100 * MIN_ADVANCE_FRACTION:g} %)")
    lead = np.array([float(np.max(np.abs(pt.spectrum))) if pt.spectrum.size else math.nan for pt in pts])
    if attractor_start and np.isfinite(lead[0]) and lead[0] > 1.0 + stability_tol:
        out.append(f"the start, converged from the motion a simulation settled on (an attractor), has a "
                   f"multiplier of modulus {lead[0]:.3g} outside the unit circle: either the map's linearisation "
                   f"is not resolved (a force that jumps on a fixed-step map?), and with it the multipliers and "
                   f"stability of the whole branch, or the settled motion was not this cycle")
    if math.isfinite(span) and span > 0:
        near = np.abs(np.diff(par)) <= SCATTER_PARAMETER_FRACTION * span
        both = (lead[:-1] > HUGE_MULTIPLIER) & (lead[1:] > HUGE_MULTIPLIER)
        with np.errstate(divide="ignore", invalid="ignore"):
            jump = np.abs(np.log(lead[1:] / lead[:-1])) > math.log(SCATTER_FACTOR)
        bad = np.nonzero(near & both & jump)[0]
        if bad.size:
            k = int(bad[0])
            out.append(f"the multipliers are not resolved: huge and scattered, {lead[k]:.3g} and {lead[k + 1]:.3g} "
                       f"at {par[k]:.6g} and {par[k + 1]:.6g} (orbits {abs(par[k + 1] - par[k]):.2g} apart; "
                       f"{bad.size} such pair(s); largest {np.nanmax(lead):.3g})")
        folds = np.sort([f.parameter for f in branch.folds() if np.isfinite(f.parameter)])
        width = FOLD_CLUSTER_FRACTION * span
        if folds.size >= FOLD_CLUSTER and width > 0:
            counts = [int(np.count_nonzero((folds >= f) & (folds <= f + width))) for f in folds]
            k = int(np.argmax(counts))
            if counts[k] >= FOLD_CLUSTER:
                inside = folds[(folds >= folds[k]) & (folds <= folds[k] + width)]
                out.append(f"{inside.size} folds within {inside[-1] - inside[0]:.3g} of each other "
                           f"({inside[0]:.6g}–{inside[-1]:.6g}): the branch zig-zags across a non-smooth stretch, "
                           f"these are not resolved folds")
    return out


class _Retry:
    """A failed step corrected again on another problem with the same unknowns whose roots include
    the branch's (:func:`continue_branch`, ``retry_problem``).

    Measured on the wagon's symmetric orbits (docs/continuation.md, "Symmetric orbits"): from
    predictors where the half-period map's chord iteration stalls in friction states, the whole
    period's converges, onto an orbit that is a root of the half map too.
    """

    def __init__(self, sc: _Scaled):
        self.sc = sc
        self.base = None            # (z, Jacobian) of the base point on the other problem
        self.rescued = 0

    def runs(self) -> int:
        return getattr(self.sc.pb, "n_runs", 0)

    def correct(self, sc: _Scaled, z, t, sigma, fz_own, failed: _Correction, *, tol, max_iter,
                broyden_iter) -> _Correction:
        if self.base is None or not np.array_equal(self.base[0], z):
            lin, _, fz = self.sc.linearize(z)
            if not lin.ok:
                return failed
            self.base = (z.copy(), fz)
        other = _correct(self.sc, z, t, sigma, self.base[1], tol=tol, max_iter=max_iter, broyden_iter=broyden_iter)
        if not other.ok:
            return failed
        # polish on the branch's own problem from there, on the same hyperplane (its base moved by
        # −σ t), with the base point's Jacobian of that problem
        own = _correct(sc, other.z - sigma * t, t, sigma, fz_own, tol=tol, max_iter=max_iter,
                       broyden_iter=broyden_iter)
        if not own.ok:
            return _Correction(own.z, False, own.iterations, own.residual, own.fresh_jacobians,
                               f"{failed.message}; converged on the whole period, but not again on the "
                               f"half-period map ({own.message})")
        self.rescued += 1
        return _Correction(own.z, True, other.iterations + own.iterations, own.residual,
                           failed.fresh_jacobians + other.fresh_jacobians + own.fresh_jacobians)


def _jump_across(sc: _Scaled, z_a, z_b, *, tol, max_iter=10, other_leg=None):
    """The branch's other leg beyond a fold that pseudo-arclength steps cannot turn.

    Near a fold at p*, two solutions exist at a parameter before it; at a corner (a fold where the
    branch is only piecewise smooth, e.g. where a stick–slip transition enters the orbit) the legs
    meet at an angle above 90°, and the corrector's hyperplane beyond the last point z_b meets
    neither. So the other leg is looked for at a fixed parameter (the corrector with the hyperplane
    p = const) from the last point reflected through itself, as on a parabola p = p* − κ s² through
    z_a and z_b: at p_b − c (p_b − p_a) from z_b + √c (z_b − z_a).

    * c = 1 (at p_a): a solution is the other leg when it is not z_a again (‖z − z_a‖ >
      ‖z_b − z_a‖/5: at a sharp turn the legs lie closer together than z_b to z_a; measured on the
      wagon, 0.44 of it) and lies near the turn (‖z − z_b‖ < 4 ‖z_b − z_a‖; scaled norms).
    * With ``other_leg(lin)`` (a test that tells the legs apart, e.g. one multiplier more or fewer
      outside the unit circle than at z_b, as across a fold) first c = 4, then c = 1, then 16: away
      from the turn, where the Jacobian is not nearly singular, the next steps along the new leg
      converge (measured on the wagon: from the orbit at c = 1, 0.7 mm/s from the fold, every step
      failed).

    Returns
    -------
    (_Correction, lin, f, fz) at the solution, or None.
    """
    gap = float(np.linalg.norm(z_b - z_a))
    if not gap > 0:
        return None
    e_p = np.zeros(z_b.size)
    e_p[-1] = 1.0
    for c in ((4.0, 1.0, 16.0) if other_leg is not None else (1.0,)):
        z0 = z_b + math.sqrt(c) * (z_b - z_a)
        z0[-1] = z_b[-1] - c * (z_b[-1] - z_a[-1])
        # Newton's method with fresh Jacobians: across a corner the derivative is not z_b's, and
        # near the turn a chord iteration wanders (measured on the wagon: at c = 4 the chord
        # iteration from the guess's Jacobian diverged, Newton converged in 5 iterations)
        cor = _correct(sc, z0, e_p, 0.0, None, tol=tol, max_iter=max_iter, broyden_iter=0)
        near = np.linalg.norm(cor.z - z_b) < 4.0 * math.sqrt(c) * gap
        if not (cor.ok and near and (c != 1.0 or np.linalg.norm(cor.z - z_a) > 0.2 * gap)):
            continue
        lin, f, fz = sc.linearize(cor.z)
        if lin.ok and (other_leg is None or other_leg(lin)):
            return cor, lin, f, fz
    return None


def _mark_jump(branch: Branch, k: int, p_last: float) -> None:
    """Record that points k and k + 1 lie on the two legs of a fold passed by :func:`_jump_across`."""
    note = (f"{PASSED_BY_A_JUMP}: the corrector failed at the smallest step beyond "
            f"{branch.parameter_name} = {p_last:.6g} {branch.parameter_unit}, and the other leg was "
            f"found at a fixed parameter just before the turn (a corner of the branch, or a turn sharper "
            f"than the smallest step)")
    folds = [s for s in branch.special if s.kind == "fold" and s.index == k]
    if folds:
        folds[-1].message += "; " + note
    else:
        a = branch.points[k]
        branch.special.append(SpecialPoint("fold", k, float(p_last), a.u.copy(), False, math.nan,
                                           complex(1.0), "detected: " + note))


def _diagnosis(problem, sc, z) -> str:
    diag = getattr(problem, "diagnose", None)
    if diag is None:
        return ""
    try:
        u, p = sc.up(z)
        return "; " + diag(u, p)
    except Exception as exc:  # a diagnosis must never hide the failure it explains
        reraise_interrupt(exc)
        return f"; (diagnosis failed: {exc})"


def _detect(problem, sc, branch, k, z_k, t_k, fz_k, ds_k, tol, locate, period_scale, locate_floquet=True):
    a, b = branch.points[k], branch.points[k + 1]
    point_data = getattr(problem, "point_data", None)
    spectrum = getattr(problem, "spectrum", None)
    if a.tangent[-1] * b.tangent[-1] < 0:
        # p(σ) is quadratic near the fold: vertex of the parabola through the two points with their slopes
        p_est = _fold_estimate(a, b, sc.sp)
        sp = SpecialPoint("fold", k, p_est, b.u.copy(), False, math.nan, complex(1.0),
                          "detected: the parameter component of the tangent changes sign")
        if locate:
            base = a if abs(a.tangent[-1]) < abs(b.tangent[-1]) else b
            u_f, p_f, ok, res, msg = locate_fold(problem, base.u, base.parameter, period_scale=period_scale,
                                                 tol=tol)
            lo, hi = sorted((a.parameter, b.parameter))
            # a fold between the two points lies beyond both parameter values (it is the turning point)
            slack = 0.01 * (hi - lo)
            beyond = (p_f >= hi - slack) if a.tangent[-1] > 0 else (p_f <= lo + slack)
            plausible = (ok and np.isfinite(p_f) and abs(p_f - p_est) <= 2 * abs(b.parameter - a.parameter) + 1e-9
                         and beyond)
            if plausible:
                sp = SpecialPoint("fold", k, float(p_f), u_f, True, res, complex(1.0), "located: " + msg)
            else:
                where = "" if not (ok and np.isfinite(p_f)) or beyond else f" at {p_f:.6g}, not beyond the points"
                sp.message = f"detected (bordered Newton: {msg}{where}); parameter from the tangents"
        if point_data and sp.located:
            try:
                sp.data = {key: v for key, v in point_data(sp.u, sp.parameter, None).items()}
            except Exception as exc:
                reraise_interrupt(exc)
                sp.data = {}
        elif "period" in b.data:
            sp.data = {"period": 0.5 * (a.data["period"] + b.data["period"])}
        osc = sp.data.get("oscillation", b.data.get("oscillation"))
        if osc is not None:
            biggest = max(float(np.nanmax(pt.data["oscillation"])) for pt in branch.points)
            if float(np.nanmax(osc)) < 1e-3 * biggest:
                # the orbits shrank onto a stationary solution: past it the section is met on the
                # other side and the same orbits come back half a period shifted
                sp.kind = "hopf"
                sp.message = "end: the orbits shrink onto a stationary solution (Hopf point); " + sp.message
        # the multiplier through +1 of the fold itself, seen one point earlier than the turn of
        # the secant (whose parameter component lags the tangent's by half a step)
        branch.special = [s for s in branch.special if not (s.kind == "branch_point" and s.index == k - 1)]
        branch.special.append(sp)
        if sp.kind == "hopf":
            return "hopf"
    if spectrum is None or not (a.spectrum.size and b.spectrum.size):
        return None
    for kind, j in _classify(a.spectrum, b.spectrum, _stability_tol(problem)):
        if kind == "branch_point" and any(s.kind == "fold" and k - 2 <= s.index <= k for s in branch.special):
            continue        # the multiplier through +1 of the fold itself
        if kind == "branch_point":
            turn = _parameter_turn(branch, k, sc)
            if turn is not None:
                branch.special.append(SpecialPoint(
                    "fold", k, turn, b.u.copy(), False, math.nan, complex(1.0),
                    f"{FOLD_BY_TURN} (the tangents' parameter components do not change sign; parameter "
                    f"from the parabola through the three points about the turn)",
                    {"period": float(b.data["period"])} if "period" in b.data else {}))
                continue
        mu_ref = [a.spectrum[j]]

        def psi(sigma, kind=kind):
            cor = _correct(sc, z_k, t_k, sigma, fz_k, tol=tol, broyden_iter=getattr(sc, "broyden_iter", 6))
            if not cor.ok:
                return math.nan
            lin, _, _ = sc.linearize(cor.z)
            mu = spectrum(lin)
            # the nearest multiplier of the same kind: over a step a fast-growing pair moves farther
            # than it lies from a real one (measured on floquet_test_rhs: 0.30 ∠ 108° at one point,
            # 1.45 ∠ 108° at the next, and the nearest to the first a real −0.03)
            same = _same_kind(mu, kind)
            if not np.any(same):
                return math.nan
            jj = int(np.flatnonzero(same)[np.argmin(np.abs(mu[same] - mu_ref[0]))])
            mu_ref[0] = mu[jj]
            psi.last = (cor.z, mu[jj], cor.residual)
            return float(mu[jj].real + 1.0) if kind == "period_doubling" else float(abs(mu[jj]) - 1.0)

        fa = a.spectrum[j].real + 1.0 if kind == "period_doubling" else abs(a.spectrum[j]) - 1.0
        fb = b.spectrum[j].real + 1.0 if kind == "period_doubling" else abs(b.spectrum[j]) - 1.0
        # within [a, b]: a multiplier just inside the tolerance on both sides of 1 counts at b
        frac = min(1.0, max(0.0, fa / (fa - fb))) if fa != fb else 0.5
        p_est = a.parameter + frac * (b.parameter - a.parameter)
        sp = SpecialPoint(kind, k, float(p_est), b.u.copy(), False, math.nan,
                          complex(a.spectrum[j] + frac * (b.spectrum[j] - a.spectrum[j])),
                          "detected: a multiplier crosses the unit circle (interpolated)")
        if locate and locate_floquet and fa * fb < 0:
            psi.last = None
            sigma, val, ok = _illinois(psi, 0.0, fa, ds_k, fb, xtol=1e-10 * max(1.0, ds_k), max_iter=16)
            # a test function that jumps (another multiplier taken up) brackets no root
            if ok and psi.last is not None and abs(val) <= LOCATE_FLOQUET_TOL:
                zz, mu_c, res = psi.last
                u_c, p_c = sc.up(zz)
                sp = SpecialPoint(kind, k, p_c, u_c, True, res, complex(mu_c),
                                  f"located by regula falsi on the arclength (test function {val:.2g})")
        if point_data and sp.located:
            try:
                sp.data = dict(point_data(sp.u, sp.parameter, None))
            except Exception as exc:
                reraise_interrupt(exc)
                sp.data = {}
        branch.special.append(sp)
    return None


def _parameter_turn(branch, k: int, sc) -> float | None:
    """The turning value of the parameter when its steps change sign at point k − 1 or k (the
    points up to k + 1 known), else None.

    The vertex of the parabola p(σ) through the extreme point and its two neighbours, σ the
    accumulated length of the scaled chords; the extreme point's own parameter if the vertex falls
    outside their arc.
    """
    pts = branch.points
    for j in (k, k - 1):
        if j < 1 or j + 1 >= len(pts):
            continue
        d0 = pts[j].parameter - pts[j - 1].parameter
        d1 = pts[j + 1].parameter - pts[j].parameter
        if d0 * d1 >= 0:
            continue
        z = [sc.z(pts[i].u, pts[i].parameter) for i in (j - 1, j, j + 1)]
        s1 = float(np.linalg.norm(z[1] - z[0]))
        s2 = s1 + float(np.linalg.norm(z[2] - z[1]))
        ps = [pts[i].parameter for i in (j - 1, j, j + 1)]
        c2, c1, c0 = np.polyfit([0.0, s1, s2], ps, 2)
        if c2 != 0.0 and 0.0 <= -c1 / (2 * c2) <= s2:
            return float(c0 - c1 * c1 / (4 * c2))
        return float(ps[1])
    return None


def _fold_estimate(a: BranchPoint, b: BranchPoint, p_scale: float) -> float:
    """Turning value of p between two points from the parameter components of their tangents.

    With t_p (scaled) linear in the arclength σ over the step h, p(σ) is the parabola
    p_a + s_p (t_a σ + (t_b − t_a) σ²/(2h)); its vertex lies at σ* = h t_a/(t_a − t_b).
    """
    ta, tb = a.tangent[-1], b.tangent[-1]
    h = b.ds if b.ds > 0 else 1.0
    s_star = h * ta / (ta - tb)
    return float(a.parameter + p_scale * (ta * s_star + (tb - ta) * s_star ** 2 / (2 * h)))


# ---------------------------------------------------------------------------------------------
# periodic orbits
# ---------------------------------------------------------------------------------------------
class PeriodicBranchProblem:
    """The continuation interface of a :class:`railhunt.dynamics.periodic.ShootingProblem`.

    ``spectrum`` gives the Floquet multipliers without the trivial one; ``point_data`` the period
    and the amplitudes of the observables (the orbit sampled every ``measure_every`` steps).
    """

    def __init__(self, shooting, measure_every: int = 1):
        self.sh = shooting
        self.measure_every = int(measure_every)

    def __getattr__(self, name):
        return getattr(self.sh, name)

    @property
    def m(self):
        return self.sh.m

    @property
    def n_runs(self):
        return self.sh.n_runs

    def residual(self, u, p):
        return self.sh.residual(u, p)

    def linearize(self, u, p):
        return self.sh.linearize(u, p)

    def spectrum(self, lin):
        from railhunt.dynamics.periodic import floquet_split

        rest, _, _ = floquet_split(lin, self.sh.scale[self.sh.active], self.sh.section.normal[self.sh.active])
        return rest

    def point_data(self, u, p, lin):
        amp, osc, _, _ = self.sh.measure(self.sh.state(u), u[-1], p, self.measure_every)
        return {"period": float(u[-1]), "amplitude": amp, "oscillation": osc}

    def diagnose(self, u, p) -> str:
        stop = self.sh.stop_text() if hasattr(self.sh, "stop_text") else ""
        return self.sh.smoothness_report(u, p) + (f"; {stop}" if stop else "")


def continue_periodic_orbits(shooting, orbit, *, checkpoint=None, signature: str = "", restored: Branch | None = None,
                             extra: dict | None = None, **kwargs) -> Branch:
    """Follow a branch of periodic orbits from a converged :class:`~railhunt.dynamics.periodic.PeriodicOrbit`.

    Parameters
    ----------
    shooting : ShootingProblem
    orbit : PeriodicOrbit or None
        The start (status "ok"), e.g. from :func:`railhunt.dynamics.periodic.find_periodic_orbit`;
        None when resuming a ``restored`` branch.
    checkpoint : path, optional
        Saved after every point (atomically); an existing checkpoint with the same ``signature``
        is resumed from its last point.
    signature : str
        Identifies the inputs (parameters, range, steps) a checkpoint belongs to.
    restored : Branch, optional
        A branch already loaded from the checkpoint.
    extra : dict, optional
        JSON-serialisable data kept with the branch (e.g. what is needed to rebuild the problem).
    **kwargs
        Passed to :func:`continue_branch` (direction, ds, p_min, p_max, max_points, …);
        ``retry_whole_period=True``: a symmetric problem's failed steps are retried on its whole
        period (``retry_problem``).
    """
    if restored is None and checkpoint:
        restored = Branch.load_checkpoint(checkpoint, signature)
    if restored is not None and not restored.points:
        restored = None
    if restored is None:
        if orbit is None or orbit.status != "ok":
            raise RailhuntInputError(f"cannot continue from this orbit ({orbit.message if orbit else 'none given'})")
        u0, p0, period = shooting.pack(orbit.state, orbit.period), orbit.parameter, orbit.period
    else:
        if restored.base is not None and restored.base.size == shooting.n:
            shooting.base = restored.base.copy()
        first = restored.points[0]
        u0, p0, period = first.u, first.parameter, float(first.u[-1])
    measure_every = kwargs.pop("measure_every", 1)
    pb = PeriodicBranchProblem(shooting, measure_every)
    if kwargs.pop("retry_whole_period", False) and shooting.symmetry is not None:
        kwargs["retry_problem"] = PeriodicBranchProblem(shooting.whole_period(), measure_every)
    user = kwargs.pop("on_point", None)

    def on_point(br):
        if extra is not None:
            br.extra = dict(extra)
        if checkpoint:
            br.save_checkpoint(checkpoint, signature)
        if user:
            user(br)
    return continue_branch(pb, u0, p0, branch=restored, on_point=on_point,
                           period_scale=kwargs.pop("period_scale", period), **kwargs)
