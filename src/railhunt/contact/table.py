"""The contact geometry table: what RSGEO gave the seed paper, as an object that saves and plots.

:func:`contact_table` runs the rigid contact search (:mod:`railhunt.contact.geometry`), then
the Hertz ellipse (:func:`railhunt.contact.hertz.hertz_semi_axes`) and Kalker's creep
coefficients (:func:`railhunt.contact.kalker.creep_coefficients`) at the nominal wheel load
for every wheelset lateral displacement y, and returns a :class:`ContactTable`.

Units: the table is in mm and rad (as the standards), creep coefficients in N, N m, N m²;
:meth:`ContactTable.kernel_arrays` gives SI arrays for the wagon model.
"""
from __future__ import annotations

import csv
import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from railhunt.contact.geometry import TrackGeometry, rigid_contact
from railhunt.errors import RailhuntInputError
from railhunt.fileio import atomic_path, jsonable, write_netcdf_atomic
from railhunt.profiles.base import Profile

#: Default shear modulus of wheel and rail steel [Pa] (model notes, *assumption*).
SHEAR_MODULUS = 8.0e10
#: Default Poisson's ratio [-] (model notes, *assumption*).
POISSON = 0.28
#: Empty Y25 wagon's static wheel load [N]: 20 900 kg × 9.81 m/s² / 8 (model notes, Table 1).
NOMINAL_WHEEL_LOAD = 20900.0 * 9.81 / 8.0

SIDES = ("left", "right")

# (name, csv name, unit, long_name); per-side entries get the suffix _left / _right
WHEELSET_COLUMNS = (
    ("delta_r", "delta_r_mm", "mm", "rolling radius difference r_left - r_right"),
    ("roll", "roll_rad", "rad", "wheelset roll angle, positive raising the left wheel"),
    ("lift", "lift_mm", "mm", "axle-centre height above the track plane minus the mean nominal radius"),
)
SIDE_COLUMNS = (
    ("radius", "radius_mm", "mm", "rolling radius at the contact"),
    ("contact_angle", "contact_angle_rad", "rad",
     "contact angle to the track plane, positive for flange-direction slopes"),
    ("wheel_contact_y", "wheel_contact_y_mm", "mm", "contact point on the wheel, profile coordinate"),
    ("rail_contact_y", "rail_contact_y_mm", "mm", "contact point on the (inclined) rail, profile coordinate"),
    ("contact_Y", "contact_Y_mm", "mm", "contact point lateral position in the track frame (Y towards the left rail)"),
    ("contact_Z", "contact_Z_mm", "mm", "contact point height in the track frame"),
    ("lever", "lever_mm", "mm", "lateral distance of the contact point from the wheelset centre along the "
     "axle: the point is at (0, ±lever, −radius) in the wheelset frame"),
    ("wheel_contact_angle", "wheel_contact_angle_rad", "rad", "contact angle to the wheelset axle (wheel profile slope)"),
    ("wheel_curvature", "wheel_curvature_per_mm", "1/mm", "wheel lateral profile curvature at the contact, positive convex"),
    ("rail_curvature", "rail_curvature_per_mm", "1/mm", "rail lateral profile curvature at the contact, positive convex"),
    ("a", "a_mm", "mm", "Hertz semi-axis in the rolling direction at the nominal load"),
    ("b", "b_mm", "mm", "Hertz semi-axis in the lateral direction at the nominal load"),
    ("hertz_constant", "hertz_constant_N_per_mm1.5", "N mm^-1.5",
     "Hertz constant C: normal force N = C delta^1.5, delta the approach along the normal"),
    ("f11", "f11_N", "N", "Kalker longitudinal creep coefficient at the nominal load"),
    ("f22", "f22_N", "N", "Kalker lateral creep coefficient at the nominal load"),
    ("f23", "f23_Nm", "N m", "Kalker lateral/spin creep coefficient at the nominal load"),
    ("f33", "f33_Nm2", "N m^2", "Kalker spin creep coefficient at the nominal load"),
    ("two_point", "two_point", "1", "second contact point with a normal gap within the two-point gap (1) or not (0)"),
    ("second_kind", "second_kind", "1", "second point: 0 none, 1 tangency (a further local minimum of the "
     "gap), 2 end of the contact's other branch across a jump (no tangency)"),
    ("second_wheel_y", "second_wheel_contact_y_mm", "mm", "second contact point on the wheel, profile coordinate"),
    ("second_rail_y", "second_rail_contact_y_mm", "mm", "second contact point on the rail, profile coordinate"),
    ("second_Y", "second_contact_Y_mm", "mm", "second contact point (on the rail) lateral position in the track frame"),
    ("second_Z", "second_contact_Z_mm", "mm", "second contact point (on the rail) height in the track frame"),
    ("second_radius", "second_radius_mm", "mm", "rolling radius at the second contact point"),
    ("second_lever", "second_lever_mm", "mm", "second contact point's distance from the wheelset centre along the axle"),
    ("second_contact_angle", "second_contact_angle_rad", "rad",
     "angle of the second point's normal (rail slope at its rail point) to the track plane"),
    ("second_wheel_contact_angle", "second_wheel_contact_angle_rad", "rad",
     "wheel profile slope at the second point, to the axle"),
    ("second_wheel_curvature", "second_wheel_curvature_per_mm", "1/mm", "wheel lateral curvature at the second point"),
    ("second_rail_curvature", "second_rail_curvature_per_mm", "1/mm", "rail lateral curvature at the second point"),
    ("second_gap", "second_gap_mm", "mm", "vertical gap below the second point's wheel point"),
    ("second_normal_gap", "second_normal_gap_mm", "mm",
     "separation of wheel and rail at the second point along its normal, at the table's pose (>= 0)"),
    ("second_hump", "second_hump_mm", "mm", "rise of the gap between the two points above the second point's "
     "gap (tangency points; below the Hertz approach the two patches merge)"),
    ("second_a", "second_a_mm", "mm", "Hertz semi-axis in the rolling direction at the second point, nominal load"),
    ("second_b", "second_b_mm", "mm", "Hertz semi-axis in the lateral direction at the second point, nominal load"),
    ("second_hertz_constant", "second_hertz_constant_N_per_mm1.5", "N mm^-1.5",
     "Hertz constant C at the second point: N = C delta^1.5"),
    ("second_f11", "second_f11_N", "N", "Kalker f11 at the second point, nominal load"),
    ("second_f22", "second_f22_N", "N", "Kalker f22 at the second point, nominal load"),
    ("second_f23", "second_f23_Nm", "N m", "Kalker f23 at the second point, nominal load"),
    ("second_f33", "second_f33_Nm2", "N m^2", "Kalker f33 at the second point, nominal load"),
    ("second_curvature_floored", "second_curvature_floored", "1",
     "second point's lateral curvature sum raised to the Hertz floor (1) or not (0)"),
    ("curvature_floored", "curvature_floored", "1", "lateral curvature sum raised to the Hertz floor (1) or not (0)"),
    ("nominal_radius", "nominal_radius_mm", "mm", "wheel radius at the tape circle r0"),
)
_FLAGS = {"two_point", "second_kind", "curvature_floored", "second_curvature_floored"}
# RigidContact per-side key → table column name (the second point's likewise with second_)
_POINT_FROM_RIGID = {"radius": "radius", "angle": "contact_angle", "wheel_y": "wheel_contact_y",
                     "rail_y": "rail_contact_y", "Y": "contact_Y", "Z": "contact_Z", "lever": "lever",
                     "wheel_angle": "wheel_contact_angle", "wheel_curvature": "wheel_curvature",
                     "rail_curvature": "rail_curvature"}
_FROM_RIGID = dict(_POINT_FROM_RIGID, two_point="two_point", second_kind="second_kind",
                   second_gap="second_gap", second_normal_gap="second_normal_gap",
                   second_hump="second_hump",
                   second_wheel_y="second_wheel_y", second_rail_y="second_rail_y",
                   second_Y="second_Y", second_Z="second_Z", second_radius="second_radius",
                   second_lever="second_lever", second_angle="second_contact_angle",
                   second_wheel_angle="second_wheel_contact_angle",
                   second_wheel_curvature="second_wheel_curvature",
                   second_rail_curvature="second_rail_curvature")


def _column_specs():
    """All columns: (variable name, csv name, unit, long_name), wheelset ones first."""
    specs = [(n, c, u, ln) for n, c, u, ln in WHEELSET_COLUMNS]
    for side in SIDES:
        for n, c, u, ln in SIDE_COLUMNS:
            specs.append((f"{n}_{side}", f"{c}_{side}", u, f"{side} wheel: {ln}"))
    return specs


COLUMNS = tuple(_column_specs())


@dataclass(eq=False)
class ContactTable:
    """Contact geometry and creep coefficients of a wheelset versus its lateral displacement.

    Parameters
    ----------
    y : ndarray
        Wheelset lateral displacement [mm], uniform grid, positive towards the left rail.
    data : dict of ndarray
        The columns of :data:`COLUMNS` by variable name (``delta_r``, ``radius_left``, ...) in
        their units (mm, rad, N, N m, N m²; flags 0/1).
    attrs : dict
        Metadata: geometry (``gauge_mm``, ``inclination``, ``tape_circle_distance_mm``,
        ``diameter_left_mm``, ...), material and load (``normal_load_N``, ``shear_modulus_Pa``,
        ``poisson``), ``rolled`` (1: roll solved, 0: EN 15302 no-roll mode), profile names.
    profiles : dict of Profile, optional
        ``wheel_left``, ``wheel_right``, ``rail_left``, ``rail_right`` (rails inclined), for
        drawing; with ``rail_shift_left`` etc. in ``attrs`` they place the profiles.

    Notes
    -----
    Sign conventions (``docs/CONVENTIONS.md``): ``delta_r = radius_left − radius_right`` rises
    with y; ``roll`` > 0 raises the left wheel; contact angles are positive for slopes rising
    towards the field side (flange direction) on both sides.
    """

    y: np.ndarray
    data: dict
    attrs: dict = field(default_factory=dict)
    profiles: dict = field(default_factory=dict)

    def __post_init__(self):
        self.y = np.asarray(self.y, dtype=float)
        missing = [n for n, *_ in COLUMNS if n not in self.data]
        if missing:
            raise RailhuntInputError(f"contact table lacks columns: {', '.join(missing[:5])}")
        for n, *_ in COLUMNS:
            arr = np.asarray(self.data[n], dtype=float)
            if arr.shape != self.y.shape:
                raise RailhuntInputError(f"contact table column {n} has {arr.size} values, y has {self.y.size}")
            self.data[n] = arr

    def __getitem__(self, name) -> np.ndarray:
        if name == "y":
            return self.y
        return self.data[name]

    @property
    def delta_r(self) -> np.ndarray:
        """Rolling radius difference r_left − r_right [mm]."""
        return self.data["delta_r"]

    @property
    def two_point_ranges(self) -> list[tuple[float, float]]:
        """Intervals of y [mm] with two-point contact on either wheel, as (start, end) pairs."""
        flag = (self.data["two_point_left"] > 0) | (self.data["two_point_right"] > 0)
        ranges, start = [], None
        for k, f in enumerate(flag):
            if f and start is None:
                start = k
            if (not f or k == flag.size - 1) and start is not None:
                end = k if f else k - 1
                ranges.append((float(self.y[start]), float(self.y[end])))
                start = None
        return ranges

    @property
    def nominal_radius(self) -> float:
        """Mean nominal wheel radius r0 [mm]."""
        return float(0.5 * (np.nanmean(self.data["nominal_radius_left"])
                            + np.nanmean(self.data["nominal_radius_right"])))

    # -- conicity -------------------------------------------------------------------
    def conicity(self, amplitudes):
        """Equivalent conicity (EN 15302) and Δr/(2y) at the given amplitudes.

        Parameters
        ----------
        amplitudes : array_like
            Lateral amplitudes of the wheelset's kinematic oscillation [mm].

        Returns
        -------
        tan_gamma_e, delta_r_over_2y : ndarray
            Equivalent conicity [-] (NaN where the table does not reach) and Δr(A)/(2A) [-].
        """
        from railhunt.contact import conicity as con

        amplitudes = np.atleast_1d(np.asarray(amplitudes, dtype=float))
        r0 = self.nominal_radius
        e0 = 0.5 * float(self.attrs.get("tape_circle_distance_mm", 1500.0))
        tan_ge = np.asarray(con.equivalent_conicity(self.y, self.delta_r, amplitudes, r0, e0), dtype=float)
        ratio = np.asarray(con.delta_r_over_2y(self.y, self.delta_r, amplitudes), dtype=float)
        return tan_ge, ratio

    # -- arrays for the wagon model ----------------------------------------------------
    def kernel_arrays(self) -> dict:
        """The table as plain contiguous float64 arrays in SI on the uniform y grid.

        Returns
        -------
        dict of ndarray
            ``y`` [m] (uniform, increasing), ``delta_r`` [m], ``roll`` [rad], ``lift`` [m];
            per side (``_left``, ``_right``): ``radius`` [m], ``lever`` [m] (along the
            axle), ``contact_angle`` [rad], ``f11``, ``f22`` [N], ``f23`` [N m], ``f33``
            [N m²], ``a``, ``b`` [m], ``hertz_constant`` [N/m^1.5]; the same with the prefix
            ``second_`` for the second point (NaN where there is none), with
            ``second_kind`` (0, 1, 2) and ``second_normal_gap`` [m]; also ``y0`` [m] and
            ``dy`` [m] of the grid (0-d arrays).

        Notes
        -----
        Meant for a numba right-hand side that interpolates LINEARLY on the uniform grid
        (index ``k = floor((y − y0)/dy)``); linear interpolation keeps the contact-point jumps
        of conformal treads as steep ramps one grid step wide instead of overshooting.
        """
        mm = 1e-3
        out = {"y": self.y * mm, "delta_r": self.delta_r * mm, "roll": self.data["roll"],
               "lift": self.data["lift"] * mm}
        for side in SIDES:
            for p in ("", "second_"):
                for name in ("radius", "lever", "a", "b"):
                    out[f"{p}{name}_{side}"] = self.data[f"{p}{name}_{side}"] * mm
                out[f"{p}contact_angle_{side}"] = self.data[f"{p}contact_angle_{side}"]
                out[f"{p}hertz_constant_{side}"] = self.data[f"{p}hertz_constant_{side}"] * 1e3 ** 1.5
                for f in ("f11", "f22", "f23", "f33"):
                    out[f"{p}{f}_{side}"] = self.data[f"{p}{f}_{side}"]
            out[f"second_kind_{side}"] = self.data[f"second_kind_{side}"]
            out[f"second_normal_gap_{side}"] = self.data[f"second_normal_gap_{side}"] * mm
        out = {k: np.ascontiguousarray(v, dtype=np.float64) for k, v in out.items()}
        out["y0"] = np.float64(out["y"][0])
        out["dy"] = np.float64((out["y"][-1] - out["y"][0]) / (out["y"].size - 1))
        return out

    # -- xarray / netCDF -------------------------------------------------------------------
    def to_xarray(self):
        """The table as an :class:`xarray.Dataset` with coordinate ``y`` [mm].

        Every variable has ``units`` and ``long_name`` attributes; the profiles (if any) are
        stored as ``<which>_profile_y`` / ``_z`` on their own point dimensions.
        """
        import xarray as xr

        ds = xr.Dataset(coords={"y": ("y", self.y, {"units": "mm", "long_name":
                                                     "wheelset lateral displacement, positive towards the left rail"})})
        for name, _, unit, long_name in COLUMNS:
            values = self.data[name]
            if name.split("_")[0] in _FLAGS or name.rsplit("_", 1)[0] in _FLAGS:
                values = values.astype(np.int8)
            ds[name] = ("y", values, {"units": unit, "long_name": long_name})
        for which, prof in self.profiles.items():
            dim = f"{which}_point"
            ds[f"{which}_profile_y"] = (dim, prof.y, {"units": "mm", "long_name": f"{which} profile {prof.name}: y (field side positive)"})
            ds[f"{which}_profile_z"] = (dim, prof.z, {"units": "mm", "long_name": f"{which} profile {prof.name}: z (up)"})
        attrs = {}
        for k, v in self.attrs.items():
            attrs[k] = int(v) if isinstance(v, bool) else v
        attrs["title"] = "railhunt wheel-rail contact table"
        ds.attrs.update(attrs)
        return ds

    @classmethod
    def from_xarray(cls, ds) -> "ContactTable":
        """Rebuild a table from :meth:`to_xarray`'s Dataset."""
        try:
            data = {name: np.asarray(ds[name].values, dtype=float) for name, *_ in COLUMNS}
        except KeyError as exc:
            raise RailhuntInputError(f"contact table dataset lacks variable {exc.args[0]}") from None
        profiles = {}
        for which in ("wheel_left", "wheel_right", "rail_left", "rail_right"):
            if f"{which}_profile_y" in ds:
                name = ds.attrs.get(f"{which}_name", which)
                profiles[which] = Profile(str(name), which.split("_")[0],
                                          np.asarray(ds[f"{which}_profile_y"].values),
                                          np.asarray(ds[f"{which}_profile_z"].values))
        attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in ds.attrs.items() if k != "title"}
        return cls(np.asarray(ds["y"].values, dtype=float), data, attrs, profiles)

    def save_netcdf(self, path) -> Path:
        """Write the table to a netCDF file (engine :func:`netcdf_engine`), atomically.

        Parameters
        ----------
        path : str or os.PathLike
            Target file; written to a temporary file in the same directory first and then
            moved into place with :func:`os.replace`.
        """
        return write_netcdf_atomic(self.to_xarray(), path)

    @classmethod
    def load_netcdf(cls, path) -> "ContactTable":
        """Read a table written by :meth:`save_netcdf`."""
        import xarray as xr

        path = Path(path)
        if not path.is_file():
            raise RailhuntInputError(f"{path}: contact table file not found")
        try:
            with xr.open_dataset(path) as ds:
                ds.load()
                return cls.from_xarray(ds)
        except RailhuntInputError:
            raise
        except (OSError, ValueError, TypeError, KeyError) as exc:
            raise RailhuntInputError(f"{path}: not a readable netCDF contact table ({type(exc).__name__})") from None

    # -- numpy (.npz): the cache's format -------------------------------------------------
    def save_npz(self, path) -> Path:
        """Write the table as a numpy ``.npz`` archive, atomically: what :func:`load_npz` reads.

        The on-disk cache of rolled tables (:mod:`railhunt.vehicle.tables`) uses this format, since
        reading it needs neither xarray nor HDF5 (0.4 s of every command that builds a vehicle);
        :meth:`save_netcdf` is the documented file for users. Same contents: the columns, the
        profiles and the attributes (in JSON)."""
        import json

        arrays = {"y": self.y, **{f"column_{n}": self.data[n] for n, *_ in COLUMNS}}
        for which, prof in self.profiles.items():
            arrays[f"profile_{which}_y"] = prof.y
            arrays[f"profile_{which}_z"] = prof.z
        attrs = {k: int(v) if isinstance(v, bool) else v for k, v in self.attrs.items()}
        meta = {"attrs": jsonable(attrs), "profiles": {w: p.name for w, p in self.profiles.items()}}
        arrays["meta"] = np.array(json.dumps(meta))
        path = Path(path)
        with atomic_path(path, ".npz.tmp") as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)
        return path

    @classmethod
    def load_npz(cls, path) -> "ContactTable":
        """Read a table written by :meth:`save_npz`."""
        import json

        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                data = {n: z[f"column_{n}"] for n, *_ in COLUMNS}
                profiles = {w: Profile(name, w.split("_")[0], z[f"profile_{w}_y"], z[f"profile_{w}_z"])
                            for w, name in meta["profiles"].items()}
                y = z["y"]
        except (OSError, ValueError, KeyError) as exc:
            raise RailhuntInputError(f"{path}: not a readable contact table archive ({type(exc).__name__})") from None
        return cls(y, data, meta["attrs"], profiles)

    # -- CSV -------------------------------------------------------------------------
    def to_csv(self, path) -> Path:
        """Write the table as CSV: a header of the column names of :data:`COLUMNS`, then rows.

        The first column is ``y_mm``; units are in the names (``_mm``, ``_rad``, ``_N``,
        ``_Nm``, ``_Nm2``, ``_per_mm``); flags are 0/1; missing values (no second point) are
        empty. Written atomically (temporary file, then :func:`os.replace`).
        """
        path = Path(path)
        names = ["y_mm"] + [c for _, c, _, _ in COLUMNS]
        cols = [self.y] + [self.data[n] for n, *_ in COLUMNS]
        flags = [False] + [n.rsplit("_", 1)[0] in _FLAGS for n, *_ in COLUMNS]
        with atomic_path(path, ".csv.tmp") as tmp:
            with open(tmp, "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(names)
                for k in range(self.y.size):
                    row = []
                    for col, flag in zip(cols, flags):
                        v = col[k]
                        if flag:
                            row.append(str(int(v)))
                        elif math.isnan(v):
                            row.append("")
                        else:
                            row.append(repr(float(v)))
                    w.writerow(row)
        return path

    @classmethod
    def from_csv(cls, path) -> "ContactTable":
        """Read a table written by :meth:`to_csv` (profiles and metadata are not in the CSV)."""
        path = Path(path)
        try:
            with open(path, newline="") as fh:
                rows = list(csv.reader(fh))
        except OSError as exc:
            raise RailhuntInputError(f"{path}: cannot read contact table ({exc.strerror})") from None
        if len(rows) < 3:
            raise RailhuntInputError(f"{path}: contact table CSV needs a header and at least two rows")
        header = rows[0]
        index = {name: i for i, name in enumerate(header)}
        wanted = ["y_mm"] + [c for _, c, _, _ in COLUMNS]
        missing = [c for c in wanted if c not in index]
        if missing:
            raise RailhuntInputError(f"{path}: contact table CSV lacks columns {', '.join(missing[:4])}")
        try:
            values = np.array([[float(r[index[c]]) if r[index[c]] != "" else np.nan for c in wanted]
                               for r in rows[1:] if r], dtype=float)
        except (ValueError, IndexError):
            raise RailhuntInputError(f"{path}: contact table CSV has a malformed row") from None
        data = {n: values[:, i + 1] for i, (n, *_) in enumerate(COLUMNS)}
        return cls(values[:, 0], data, {"source": str(path)})

    def plot(self, **kwargs):
        """Draw the table; see :func:`railhunt.plots.plot_contact_table`. Returns the Figure."""
        from railhunt.plots import plot_contact_table

        return plot_contact_table(self, **kwargs)


def contact_table(wheel: Profile, rail: Profile, geometry: TrackGeometry | None = None, *,
                  wheel_right: Profile | None = None, rail_right: Profile | None = None,
                  y_max: float = 12.0, dy: float = 0.05, roll: bool = True,
                  normal_load: float = NOMINAL_WHEEL_LOAD, shear_modulus: float = SHEAR_MODULUS,
                  poisson: float = POISSON, two_point_gap: float = 0.1,
                  two_point_separation: float = 2.0, second_point_gap: float = 1.0,
                  second_point_rise: float = 0.0, min_curvature_ratio: float = 0.03,
                  y_values=None, progress=None) -> ContactTable:
    """Contact geometry table with Hertz ellipses and Kalker coefficients at the nominal load.

    Parameters
    ----------
    wheel : Profile
        Left wheel profile [mm] (also the right one unless ``wheel_right`` is given).
    rail : Profile
        Left rail profile [mm], upright unless ``geometry.inclination`` is 0 (also the right).
    geometry : TrackGeometry, optional
        Gauge [mm], inclination 1:N, tape-circle distance [mm], diameters [mm].
    wheel_right, rail_right : Profile, optional
        Right-side profiles, in their own field-positive coordinates.
    y_max, dy : float
        Range ±y_max and step of the wheelset lateral displacement [mm].
    roll : bool
        Solve roll and lift (True, the dynamics' table) or not (False, EN 15302 Annex E).
    normal_load : float
        Nominal normal load per wheel N0 [N]; default the empty Y25's static wheel load
        20 900 kg × 9.81 / 8 = 25.6 kN.
    shear_modulus : float
        G [Pa] of wheel and rail (default 8.0e10); Young's modulus E = 2 G (1 + ν).
    poisson : float
        ν [-] (default 0.28).
    two_point_gap, two_point_separation, second_point_gap, second_point_rise : float
        Second contact points and the two-point flag, see
        :func:`railhunt.contact.geometry.rigid_contact` [mm]: second points are reported up
        to a normal gap of ``second_point_gap`` (default 1 mm) and flagged ``two_point`` up
        to ``two_point_gap`` (0.1 mm).
    min_curvature_ratio : float
        Floor of the lateral relative curvature as a fraction of the longitudinal one [-]
        (default 0.03, which keeps b/a below about 9.5, inside Kalker's Table E.3). Nearly
        conformal contacts (curvature sum → 0) are non-Hertzian; the floor bounds b and is
        flagged per row in ``curvature_floored_*``.
    y_values : array_like, optional
        Explicit increasing grid of y [mm] instead of ±y_max by dy (see :func:`rigid_contact`).
    progress : callable, optional
        ``progress(done, total)`` after each y (see :func:`rigid_contact`).

    Returns
    -------
    ContactTable

    Notes
    -----
    Principal curvatures at a contact (both bodies, convex positive):

    * wheel, rolling direction: ``cos(δw)/r`` with r the rolling radius and δw the contact
      angle to the axle (the wheel profile slope): normal curvature of the wheel's parallel
      circle by Meusnier's theorem (do Carmo, Differential Geometry of Curves and Surfaces,
      §3-2); rail, rolling direction: 0 (straight track).
    * lateral: the profile curvatures ``z''/(1 + z'²)^(3/2)`` of wheel and rail (wheel
      material above its curve, rail below).

    The Hertz constant C of each point (``hertz_constant_*``, ``second_hertz_constant_*``)
    gives its normal force from its approach δ along the normal, ``N = C δ^1.5``
    (:func:`railhunt.contact.hertz.hertz_constant`, Johnson, Contact Mechanics §4.2(b));
    at the nominal load the approach is ``δ0 = (N0/C)^(2/3)``. The second points
    (``second_*``; :func:`railhunt.contact.geometry.rigid_contact`) get the same Hertz and
    Kalker columns at the same nominal load N0, from their own curvatures.

    Doubt: the principal directions of the wheel surface are taken along x and y (exact for a
    surface of revolution, and the rail is prismatic), so the Hertz axes are along x and y.
    """
    geometry = geometry or TrackGeometry()
    for name, val in (("normal load [N]", normal_load), ("shear modulus [Pa]", shear_modulus)):
        if not (isinstance(val, numbers.Real) and math.isfinite(val) and val > 0):
            raise RailhuntInputError(f"{name} must be positive and finite, got {val!r}")
    if not (0.0 <= poisson < 0.5):
        raise RailhuntInputError(f"Poisson's ratio must be in [0, 0.5), got {poisson!r}")
    if not (two_point_gap > 0 and math.isfinite(two_point_gap)):
        raise RailhuntInputError(f"two-point gap must be positive, got {two_point_gap!r}")
    rc = rigid_contact(wheel, rail, geometry, wheel_right=wheel_right, rail_right=rail_right,
                       y_max=y_max, dy=dy, roll=roll, two_point_gap=two_point_gap,
                       two_point_separation=two_point_separation, second_point_gap=second_point_gap,
                       second_point_rise=second_point_rise, y_values=y_values, progress=progress)
    data = {"delta_r": rc.delta_r, "roll": rc.roll, "lift": rc.lift}
    for side, d, w in zip(SIDES, (rc.left, rc.right), rc.wheels):
        for key, col in _FROM_RIGID.items():
            data[f"{col}_{side}"] = np.asarray(d[key], dtype=float)
        for prefix in ("", "second_"):
            cols = _elastic_columns(d[f"{prefix}radius"], d[f"{prefix}wheel_angle"],
                                    d[f"{prefix}wheel_curvature"], d[f"{prefix}rail_curvature"],
                                    normal_load, shear_modulus, poisson, min_curvature_ratio)
            for name, values in cols.items():
                data[f"{prefix}{name}_{side}"] = values
        data[f"nominal_radius_{side}"] = np.full(rc.y.size, w.r0)
    attrs = {
        "gauge_mm": geometry.gauge, "inclination": geometry.inclination,
        "tape_circle_distance_mm": geometry.tape_circle_distance,
        "diameter_left_mm": geometry.diameter_left, "diameter_right_mm": geometry.diameter_right,
        "normal_load_N": float(normal_load), "shear_modulus_Pa": float(shear_modulus),
        "poisson": float(poisson), "rolled": int(rc.rolled),
        "two_point_gap_mm": rc.two_point_gap, "two_point_separation_mm": rc.two_point_separation,
        "second_point_gap_mm": rc.second_point_gap, "free_play_mm": rc.free_play,
        "min_curvature_ratio": float(min_curvature_ratio),
    }
    profiles = {}
    for side, w, rl in zip(SIDES, rc.wheels, rc.rails):
        profiles[f"wheel_{side}"] = w.profile
        profiles[f"rail_{side}"] = rl.profile
        attrs[f"wheel_{side}_name"] = w.profile.name
        attrs[f"rail_{side}_name"] = rl.profile.name
        attrs[f"rail_shift_{side}_mm"] = rl.shift
        attrs[f"rail_top_{side}_mm"] = rl.top
    return ContactTable(rc.y.copy(), data, attrs, profiles)


def _elastic_columns(radius, wheel_angle, wheel_curvature, rail_curvature, normal_load,
                     shear_modulus, poisson, min_curvature_ratio):
    """Hertz semi-axes, Hertz constant and Kalker coefficients of contact points at one load.

    Parameters
    ----------
    radius : ndarray
        Rolling radius [mm] (NaN: no point; its columns are NaN, its flag 0).
    wheel_angle : ndarray
        Contact angle to the axle [rad].
    wheel_curvature, rail_curvature : ndarray
        Lateral body curvatures [1/mm], convex positive.
    normal_load : float
        N0 [N].
    shear_modulus, poisson : float
        G [Pa], ν [-].
    min_curvature_ratio : float
        Floor of the lateral curvature sum as a fraction of the rolling-direction one [-].

    Returns
    -------
    dict of ndarray
        ``a``, ``b`` [mm], ``hertz_constant`` [N/mm^1.5], ``f11``, ``f22`` [N], ``f23``
        [N m], ``f33`` [N m²], ``curvature_floored`` (0/1), by column name.

    Notes
    -----
    See :func:`contact_table` for the curvatures; the Hertz constant is
    :func:`railhunt.contact.hertz.hertz_constant` (Johnson, Contact Mechanics §4.2(b)),
    converted from N/m^1.5 to N/mm^1.5 by 10^(−4.5).
    """
    from railhunt.contact.hertz import hertz_constant, hertz_semi_axes
    from railhunt.contact.kalker import creep_coefficients

    radius = np.asarray(radius, dtype=float)
    ok = np.isfinite(radius)
    out = {name: np.full(radius.shape, np.nan) for name in ("a", "b", "hertz_constant", "f11", "f22", "f23", "f33")}
    out["curvature_floored"] = np.zeros(radius.shape)
    if not np.any(ok):
        return out
    young = 2.0 * shear_modulus * (1.0 + poisson)
    kx = np.cos(np.asarray(wheel_angle)[ok]) / (radius[ok] * 1e-3)                # Meusnier; rail 0
    ky = (np.asarray(wheel_curvature)[ok] + np.asarray(rail_curvature)[ok]) * 1e3  # [1/m]
    floor = min_curvature_ratio * kx
    floored = ky < floor
    ky = np.where(floored, floor, ky)
    a, b = hertz_semi_axes(kx, ky, normal_load, young, poisson)
    f11, f22, f23, f33 = creep_coefficients(a, b, shear_modulus, poisson)
    c = hertz_constant(kx, ky, young, poisson)
    for name, values in (("a", np.asarray(a) * 1e3), ("b", np.asarray(b) * 1e3),
                         ("hertz_constant", np.asarray(c) * 10.0 ** -4.5), ("f11", f11), ("f22", f22),
                         ("f23", f23), ("f33", f33), ("curvature_floored", floored.astype(float))):
        out[name][ok] = values
    return out
