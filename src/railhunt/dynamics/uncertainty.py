"""Uncertainty quantification of scalar outputs over independent uncertain inputs.

Model-independent: inputs are named numbers with a distribution (:class:`Uncertain`), an output
is an array of values, one per sample. The machinery rests on two libraries:

- chaospy (polynomial chaos): the quasi-random sample of the inputs (Sobol' sequence), the
  orthonormal polynomials of their distribution and the least-squares fit of the expansion
  (point collocation). Mean, variance and Sobol' indices follow from its coefficients (Sudret
  2008, "Global sensitivity analysis using polynomial chaos expansions", Reliab. Eng. Syst. Saf.
  93, eqs. 36–41); quantiles from the expansion evaluated on a large sample of the inputs.
- SALib (Saltelli's design, ``--method saltelli``): the Saltelli sample and its first-order and
  total indices with bootstrap confidence intervals, cross-checked against the expansion fitted
  on the same runs.

Every estimate is also made on the first N/8, N/4, N/2 of the samples (the Sobol' sequence and
the Saltelli design are nested: their first n points are the design of n), so that a result says
how far it has converged. The expansion is fitted in standardised inputs (a uniform input on
[−1, 1], a normal one with mean 0 and standard deviation 1), which keeps the polynomials'
monomial coefficients of order one whatever the inputs' units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from railhunt.errors import RailhuntInputError, read_toml

__all__ = ["Uncertain", "Statistics", "parse_vary", "read_uncertain_toml", "uncertain_from_table", "design",
           "analyse", "runs_per_sample", "METHODS", "QUANTILES"]

#: Sampling designs: "pce" (Sobol' sequence, polynomial chaos) and "saltelli" (Saltelli's design
#: for SALib's estimators, and the polynomial chaos fitted on the same runs).
METHODS = ("pce", "saltelli")
#: Quantiles reported [-].
QUANTILES = (0.05, 0.5, 0.95)
#: Largest order of the polynomial chaos by default [-].
DEFAULT_ORDER = 4
#: Samples per term of the expansion at least (least squares needs > 1; 2–3 is usual: Hosder,
#: Walters and Balch 2007, AIAA 2007-1939) [-].
OVERSAMPLING = 2.0
#: Points of the inputs' Sobol' sequence on which the fitted expansion is evaluated for its
#: quantiles and its density [-].
SURROGATE_SAMPLES = 8192
#: Seed of the Saltelli design's scrambled Sobol' sequence: the design, and so each run's
#: parameter values, must be the same at every call for a rerun to find its runs.
SALTELLI_SEED = 27
#: Converged: from N/2 to N samples the mean moves by at most this × the standard deviation
#: (plus the output's resolution) [-] ...
CONVERGED_MEAN = 0.02
#: ... no total index moves by more than this [-] ...
CONVERGED_INDEX = 0.05
#: ... and the expansion's leave-one-out error is at most this fraction of the variance [-].
MAX_LOO_ERROR = 0.01
#: The fractions of the samples at which the estimates are repeated [-].
LEVELS = (1 / 8, 1 / 4, 1 / 2, 1.0)

_KEYS = {"distribution", "low", "high", "mean", "sd", "unit", "source"}


@dataclass(frozen=True)
class Uncertain:
    """One uncertain input and its distribution.

    Parameters
    ----------
    name : str
        Name of the input (for a vehicle: the dotted name of a description's parameter).
    distribution : str
        "uniform" (between ``low`` and ``high``) or "normal" (``mean``, ``sd``), truncated to
        [``low``, ``high``] where either is finite.
    low, high : float
        Bounds [unit of the input]; for "normal" optional (default ±inf: not truncated).
    mean, sd : float
        Mean and standard deviation of "normal" (of the normal before truncation) [unit].
    unit : str
        Unit of the input (for messages and tables).
    source : str
        Where the distribution comes from (a standard, a measurement, an assumption).
    """

    name: str
    distribution: str
    low: float = -math.inf
    high: float = math.inf
    mean: float = math.nan
    sd: float = math.nan
    unit: str = ""
    source: str = ""

    def __post_init__(self):
        where = f"uncertain parameter '{self.name}'"
        if self.distribution not in ("uniform", "normal"):
            raise RailhuntInputError(f"{where}: distribution must be uniform or normal, got {self.distribution!r}")
        for key in ("low", "high", "mean", "sd"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise RailhuntInputError(f"{where}: {key} must be a number, got {v!r}")
        if self.distribution == "uniform":
            if not (math.isfinite(self.low) and math.isfinite(self.high)):
                raise RailhuntInputError(f"{where}: a uniform distribution needs finite low and high, "
                                         f"got {self.low:g}, {self.high:g}")
            if not math.isnan(self.mean) or not math.isnan(self.sd):
                raise RailhuntInputError(f"{where}: a uniform distribution takes low and high, not mean or sd")
        else:
            if not (math.isfinite(self.mean) and math.isfinite(self.sd)):
                raise RailhuntInputError(f"{where}: a normal distribution needs a finite mean and sd")
            if not self.sd > 0:
                raise RailhuntInputError(f"{where}: sd must be positive, got {self.sd:g}")
            if math.isnan(self.low) or math.isnan(self.high):
                raise RailhuntInputError(f"{where}: low and high must be numbers")
        if not self.low < self.high:
            raise RailhuntInputError(f"{where}: low must be below high, got {self.low:g} and {self.high:g}")

    @property
    def truncated(self) -> bool:
        return self.distribution == "normal" and (math.isfinite(self.low) or math.isfinite(self.high))

    def describe(self) -> str:
        """The distribution in words: ``uniform on [0.15, 0.25] -``."""
        unit = f" {self.unit}" if self.unit not in ("", "-") else ""
        if self.distribution == "uniform":
            return f"uniform on [{self.low:.6g}, {self.high:.6g}]{unit}"
        text = f"normal, mean {self.mean:.6g}, sd {self.sd:.6g}{unit}"
        if self.truncated:
            text += f", truncated to [{self.low:.6g}, {self.high:.6g}]"
        return text

    # -- standardised input ξ = (x − centre)/scale ------------------------------------------------
    @property
    def centre(self) -> float:
        return 0.5 * (self.low + self.high) if self.distribution == "uniform" else self.mean

    @property
    def scale(self) -> float:
        return 0.5 * (self.high - self.low) if self.distribution == "uniform" else self.sd

    def standard(self):
        """chaospy distribution of the standardised input ξ: U(−1, 1), N(0, 1) or N(0, 1)
        truncated to the standardised bounds."""
        import chaospy

        if self.distribution == "uniform":
            return chaospy.Uniform(-1.0, 1.0)
        if not self.truncated:
            return chaospy.Normal(0.0, 1.0)
        lo, hi = (self.low - self.mean) / self.sd, (self.high - self.mean) / self.sd
        return chaospy.TruncNormal(lower=lo, upper=hi, mu=0.0, sigma=1.0)

    def salib(self) -> tuple[str, list]:
        """SALib's name and bounds of the distribution."""
        if self.distribution == "uniform":
            return "unif", [self.low, self.high]
        if self.truncated:
            return "truncnorm", [self.low, self.high, self.mean, self.sd]
        return "norm", [self.mean, self.sd]

    def to_dict(self) -> dict:
        out = {"distribution": self.distribution, "unit": self.unit}
        if self.source:
            out["source"] = self.source
        if self.distribution == "uniform" or self.truncated:
            out.update(low=self.low, high=self.high)
        if self.distribution == "normal":
            out.update(mean=self.mean, sd=self.sd)
        return out


def uncertain_from_table(name: str, table: dict, where: str) -> Uncertain:
    """An :class:`Uncertain` from a TOML table ``{distribution, low, high, mean, sd, unit}``
    (unknown keys are errors)."""
    if not isinstance(table, dict):
        raise RailhuntInputError(f"{where}: uncertain parameter '{name}' must be a table")
    extra = sorted(set(table) - _KEYS)
    if extra:
        raise RailhuntInputError(f"{where}: uncertain parameter '{name}': unknown key '{extra[0]}' "
                                 f"(allowed: {', '.join(sorted(_KEYS))})")
    if "distribution" not in table:
        raise RailhuntInputError(f"{where}: uncertain parameter '{name}' needs its distribution (uniform or normal)")
    dist = table["distribution"]
    need = ("low", "high") if dist == "uniform" else ("mean", "sd") if dist == "normal" else ()
    for key in need:
        if key not in table:
            raise RailhuntInputError(f"{where}: uncertain parameter '{name}': a {dist} distribution needs '{key}'")
    unit, source = table.get("unit", ""), table.get("source", "")
    if not isinstance(unit, str) or not isinstance(source, str):
        raise RailhuntInputError(f"{where}: uncertain parameter '{name}': unit and source must be strings")
    kwargs = {k: table[k] for k in ("low", "high", "mean", "sd") if k in table}
    try:
        return Uncertain(name, dist, unit=unit, source=source, **kwargs)
    except RailhuntInputError as exc:
        raise RailhuntInputError(f"{where}: {exc}") from None


def read_uncertain_toml(path) -> list[Uncertain]:
    """The uncertain inputs of a TOML file: one table ``[uncertain.<name>]`` per input; a dotted
    name either quoted (``[uncertain."primary.stiffness"]``) or as nested tables
    (``[uncertain.primary.stiffness]``)."""
    path = Path(path)
    data = read_toml(path)
    extra = sorted(set(data) - {"uncertain"})
    if extra:
        raise RailhuntInputError(f"{path}: unknown section '{extra[0]}' (the file holds [uncertain.<name>] tables)")
    top = data.get("uncertain")
    if not isinstance(top, dict) or not top:
        raise RailhuntInputError(f"{path}: no [uncertain.<name>] table")
    out = []

    def walk(node, prefix):
        for key, value in node.items():
            name = f"{prefix}{key}"
            if isinstance(value, dict) and "distribution" not in value and value and \
                    all(isinstance(v, dict) for v in value.values()):
                walk(value, name + ".")
            else:
                out.append(uncertain_from_table(name, value, str(path)))

    walk(top, "")
    return out


def parse_vary(text: str, option: str = "--vary") -> Uncertain:
    """``KEY=LO:HI`` → a uniform :class:`Uncertain` on [LO, HI]."""
    key, sep, rng = str(text).partition("=")
    key = key.strip()
    if not sep or not key or ":" not in rng:
        raise RailhuntInputError(f"{option} expects KEY=LO:HI (uniform between LO and HI), got {text!r}")
    lo_text, _, hi_text = rng.partition(":")
    try:
        lo, hi = float(lo_text), float(hi_text)
    except ValueError:
        raise RailhuntInputError(f"{option} {text!r}: LO and HI must be numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise RailhuntInputError(f"{option} {text!r}: LO and HI must be finite")
    if not lo < hi:
        raise RailhuntInputError(f"{option} {text!r}: LO must be below HI")
    return Uncertain(key, "uniform", low=lo, high=hi)


# -- designs --------------------------------------------------------------------------------------

def _joint(inputs):
    import chaospy

    return chaospy.J(*[u.standard() for u in inputs])


def runs_per_sample(inputs, method: str) -> int:
    """Runs per base sample of a design: 1 for "pce", D + 2 for Saltelli's (first-order and total
    indices)."""
    return 1 if method == "pce" else len(inputs) + 2


def design(inputs, n: int, method: str = "pce") -> np.ndarray:
    """The input values of the runs [n_runs, D] in the inputs' units.

    "pce": the first ``n`` points of the Sobol' sequence of the inputs' joint distribution
    (chaospy, ``rule="sobol"``). "saltelli": SALib's Saltelli design on ``n`` base samples,
    ``n (D + 2)`` runs (no second-order indices), its Sobol' sequence scrambled with
    :data:`SALTELLI_SEED`. Both are nested: the design of n is the first rows of the design of 2n.
    """
    if method not in METHODS:
        raise RailhuntInputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if method == "pce":
        xi = np.atleast_2d(_joint(inputs).sample(int(n), rule="sobol")).T
        return np.array([u.centre for u in inputs]) + xi * np.array([u.scale for u in inputs])
    import warnings

    from SALib.sample import sobol as saltelli

    with warnings.catch_warnings():
        # scipy warns that a Sobol' sequence of n ≠ 2^k points loses its balance; the callers ask for 2^k
        warnings.simplefilter("ignore", UserWarning)
        return saltelli.sample(_problem(inputs), int(n), calc_second_order=False, scramble=True, seed=SALTELLI_SEED)


def _problem(inputs) -> dict:
    dists = [u.salib() for u in inputs]
    return {"num_vars": len(inputs), "names": [u.name for u in inputs], "bounds": [b for _, b in dists],
            "dists": [d for d, _ in dists]}


# -- analysis -------------------------------------------------------------------------------------

@dataclass
class Statistics:
    """Statistics of one output over the uncertain inputs.

    Attributes
    ----------
    name, unit : str
        The output and its unit.
    parameters : list of str
        The inputs, in the order of the index arrays.
    n_runs, n_used : int
        Runs of the design, and those with a finite value (the others are left out).
    mean, sd : float
        Mean and standard deviation [unit], from the expansion's coefficients.
    quantiles : ndarray (3,)
        The :data:`QUANTILES` [unit], of the expansion evaluated on :data:`SURROGATE_SAMPLES`
        points of the inputs' Sobol' sequence.
    first_order, total : ndarray (D,)
        Sobol' indices from the expansion [-].
    order : int
        Order of the expansion fitted on all runs.
    loo_error : float
        Its leave-one-out error over the variance [-] (Blatman and Sudret 2010).
    sample_mean, sample_sd, sample_quantiles :
        The same statistics of the runs themselves (for the Saltelli design of its A and B rows,
        which are a sample of the inputs' distribution; the nested Sobol' points in "pce").
    salib_first_order, salib_total, salib_first_order_conf, salib_total_conf : ndarray (D,) or None
        SALib's estimates and their 95 % bootstrap half-widths (Saltelli design only).
    levels : ndarray (L,)
        Runs used at each convergence level (the first N/8, N/4, N/2, N).
    level_order : ndarray (L,)
        Expansion order at each level (0: too few runs for order 1).
    level_mean, level_sd : ndarray (L,)
    level_quantiles : ndarray (L, 3)
    level_first_order, level_total : ndarray (L, D)
        The estimates at each level (NaN where the level has too few runs).
    level_salib_total : ndarray (L, D) or None
    surrogate : ndarray (SURROGATE_SAMPLES,)
        The expansion at the quantiles' sample [unit] (for a density).
    status, message : str
        "ok" (converged by the criteria of this module), "unconverged", "partial" (some runs
        without a value: the statistics are those of the others) or "failed".
    """

    name: str
    unit: str
    parameters: list
    n_runs: int
    n_used: int
    mean: float
    sd: float
    quantiles: np.ndarray
    first_order: np.ndarray
    total: np.ndarray
    order: int
    loo_error: float
    sample_mean: float
    sample_sd: float
    sample_quantiles: np.ndarray
    levels: np.ndarray
    level_order: np.ndarray
    level_mean: np.ndarray
    level_sd: np.ndarray
    level_quantiles: np.ndarray
    level_first_order: np.ndarray
    level_total: np.ndarray
    surrogate: np.ndarray
    status: str = "ok"
    message: str = ""
    salib_first_order: np.ndarray | None = None
    salib_total: np.ndarray | None = None
    salib_first_order_conf: np.ndarray | None = None
    salib_total_conf: np.ndarray | None = None
    level_salib_total: np.ndarray | None = None
    resolution: float = 0.0
    notes: list = field(default_factory=list)


def _n_terms(order: int, dim: int) -> int:
    return math.comb(order + dim, dim)


def _order_for(n: int, dim: int, max_order: int) -> int:
    """The largest order ≤ ``max_order`` with at least :data:`OVERSAMPLING` runs per term (0: none)."""
    p = 0
    while p < max_order and _n_terms(p + 1, dim) * OVERSAMPLING <= n:
        p += 1
    return p


@dataclass
class _Fit:
    mean: float
    sd: float
    first_order: np.ndarray
    total: np.ndarray
    loo_error: float
    poly: object


def _fit(inputs, xi, y, order: int) -> _Fit:
    """Least-squares polynomial chaos of ``order`` on standardised inputs ``xi`` [n, D] (chaospy);
    mean, variance and indices from its orthonormal coefficients (Sudret 2008, eqs. 36–41)."""
    import chaospy

    joint = _joint(inputs)
    expansion = chaospy.generate_expansion(order, joint, normed=True)
    poly, coef, design_matrix = chaospy.fit_regression(expansion, xi.T, y, retall=2)
    # each term is a product of univariate orthonormal polynomials: its degree in input i is the
    # largest exponent of q_i among its monomials
    nonzero = np.asarray(expansion.coefficients) != 0                    # (monomial, term)
    exponents = np.asarray(expansion.exponents).reshape(nonzero.shape[0], len(inputs))
    alpha = np.max(np.where(nonzero[:, :, None], exponents[:, None, :], 0), axis=0)     # (term, input)
    c2 = np.asarray(coef, dtype=float) ** 2
    const = ~np.any(alpha > 0, axis=1)
    var = float(np.sum(c2[~const]))
    mean = float(np.sum(np.asarray(coef)[const]))
    active = alpha > 0
    only = active & (np.sum(active, axis=1, keepdims=True) == 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        s1 = np.array([np.sum(c2[only[:, i]]) for i in range(len(inputs))]) / var
        st = np.array([np.sum(c2[active[:, i]]) for i in range(len(inputs))]) / var
    # leave-one-out residuals of linear least squares: r_i/(1 − h_ii), h the hat matrix's diagonal
    q, _ = np.linalg.qr(np.asarray(design_matrix, dtype=float))
    h = np.sum(q ** 2, axis=1)
    resid = y - np.asarray(poly(*xi.T), dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        loo = float(np.mean((resid / (1.0 - h)) ** 2) / np.var(y)) if np.var(y) > 0 else 0.0
    return _Fit(mean, math.sqrt(var), s1, st, loo, poly)


def _standardise(inputs, x) -> np.ndarray:
    return (np.asarray(x, dtype=float) - np.array([u.centre for u in inputs])) / np.array([u.scale for u in inputs])


def _surrogate_points(inputs) -> np.ndarray:
    return np.atleast_2d(_joint(inputs).sample(SURROGATE_SAMPLES, rule="sobol")).T


def _salib(inputs, y):
    """SALib's first-order and total indices (and their 95 % half-widths) of a Saltelli design's outputs."""
    import contextlib
    import io
    import warnings

    from SALib.analyze import sobol as sobol_analyze

    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        si = sobol_analyze.analyze(_problem(inputs), np.asarray(y, dtype=float), calc_second_order=False,
                                   seed=SALTELLI_SEED)
    return (np.asarray(si["S1"], float), np.asarray(si["ST"], float), np.asarray(si["S1_conf"], float),
            np.asarray(si["ST_conf"], float))


def analyse(inputs, x, y, *, method: str = "pce", order: int = DEFAULT_ORDER, name: str = "output",
            unit: str = "", resolution: float = 0.0) -> Statistics:
    """Statistics and Sobol' indices of one output, and their convergence with the number of runs.

    Parameters
    ----------
    inputs : sequence of Uncertain
    x : ndarray (n_runs, D)
        The runs' input values [their units] in the order of :func:`design` (nested designs: the
        first rows are the smaller design).
    y : ndarray (n_runs,)
        The output of each run [unit]; NaN for a run without a value (left out of the expansion;
        SALib needs every run of a Saltelli design).
    method : str
        The design the runs come from (:data:`METHODS`).
    order : int
        Largest order of the expansion (lower where there are too few runs:
        :data:`OVERSAMPLING` runs per term).
    name, unit : str
        The output's name and unit (for messages).
    resolution : float
        The output's own resolution [unit] (e.g. a bisection's tolerance): a change of the mean
        within it counts as converged.
    """
    x = np.asarray(x, dtype=float).reshape(len(y), len(inputs))
    y = np.asarray(y, dtype=float)
    dim = len(inputs)
    if order < 1:
        raise RailhuntInputError(f"the order of the polynomial chaos must be at least 1, got {order}")
    block = runs_per_sample(inputs, method)
    n_base = len(y) // block
    levels = sorted({max(1, int(round(f * n_base))) * block for f in LEVELS})
    xi = _standardise(inputs, x)
    good = np.isfinite(y)
    surrogate_xi = _surrogate_points(inputs)
    nan_d = np.full(dim, np.nan)

    rows = []
    for n in levels:
        use = good[:n]
        p = _order_for(int(np.sum(use)), dim, order)
        if p == 0:
            rows.append((n, 0, math.nan, math.nan, np.full(3, np.nan), nan_d, nan_d, None, None))
            continue
        f = _fit(inputs, xi[:n][use], y[:n][use], p)
        sur = np.asarray(f.poly(*surrogate_xi.T), dtype=float)
        rows.append((n, p, f.mean, f.sd, np.quantile(sur, QUANTILES), f.first_order, f.total, f, sur))
    full = rows[-1]
    f = full[7]
    sample = y[good] if method == "pce" else y[:n_base * block].reshape(n_base, block)[:, [0, -1]].ravel()
    sample = sample[np.isfinite(sample)]
    st = Statistics(
        name=name, unit=unit, parameters=[u.name for u in inputs], n_runs=len(y), n_used=int(np.sum(good)),
        mean=full[2], sd=full[3], quantiles=full[4], first_order=full[5], total=full[6], order=full[1],
        loo_error=f.loo_error if f is not None else math.nan,
        sample_mean=float(np.mean(sample)) if sample.size else math.nan,
        sample_sd=float(np.std(sample, ddof=1)) if sample.size > 1 else math.nan,
        sample_quantiles=np.quantile(sample, QUANTILES) if sample.size else np.full(3, np.nan),
        levels=np.array([r[0] for r in rows]), level_order=np.array([r[1] for r in rows]),
        level_mean=np.array([r[2] for r in rows]), level_sd=np.array([r[3] for r in rows]),
        level_quantiles=np.array([r[4] for r in rows]), level_first_order=np.array([r[5] for r in rows]),
        level_total=np.array([r[6] for r in rows]),
        surrogate=full[8] if full[8] is not None else np.full(SURROGATE_SAMPLES, np.nan), resolution=resolution)
    if method == "saltelli":
        _add_salib(st, inputs, y, levels, block)
    _judge(st, y)
    return st


def _add_salib(st: Statistics, inputs, y, levels, block):
    dim = len(inputs)
    lv = []
    for n in levels:
        if np.all(np.isfinite(y[:n])) and n // block >= 2:
            lv.append(_salib(inputs, y[:n])[1])
        else:
            lv.append(np.full(dim, np.nan))
    st.level_salib_total = np.array(lv)
    if np.all(np.isfinite(y)):
        st.salib_first_order, st.salib_total, st.salib_first_order_conf, st.salib_total_conf = _salib(inputs, y)
    else:
        st.salib_first_order = st.salib_total = st.salib_first_order_conf = st.salib_total_conf = np.full(dim, np.nan)
        st.notes.append("SALib's indices need every run of the design: not computed")


def _judge(st: Statistics, y) -> None:
    """Status and message of one output's statistics."""
    unit = f" {st.unit}" if st.unit else ""
    n_bad = st.n_runs - st.n_used
    if st.order == 0:
        st.status = "failed"
        st.message = (f"{st.name}: {st.n_used} of {st.n_runs} runs have a value, too few for a polynomial chaos of "
                      f"order 1 in {len(st.parameters)} inputs")
        return
    problems = []
    prev = [k for k in range(len(st.levels) - 1) if st.level_order[k] > 0]
    if prev:
        k = prev[-1]
        dm = abs(st.mean - st.level_mean[k])
        dst = float(np.nanmax(np.abs(st.total - st.level_total[k])))
        if dm > CONVERGED_MEAN * st.sd + st.resolution:
            problems.append(f"the mean moved by {dm:.3g}{unit} from {st.levels[k]} to {st.levels[-1]} runs")
        if dst > CONVERGED_INDEX:
            problems.append(f"a total index moved by {dst:.2f} from {st.levels[k]} to {st.levels[-1]} runs")
    else:
        problems.append("no smaller design to compare with")
    if not st.loo_error <= MAX_LOO_ERROR:
        # a quantity that jumps with the inputs is no polynomial: the runs' own statistics still stand
        problems.append(f"the expansion's leave-one-out error is {100 * st.loo_error:.2g} % of the variance "
                        f"(the runs themselves: mean {st.sample_mean:.5g}{unit}, 5/50/95 % "
                        + "/".join(f"{v:.4g}" for v in st.sample_quantiles) + ")")
    if st.resolution > 0 and st.sd < 2 * st.resolution:
        problems.append(f"the spread (sd {st.sd:.3g}{unit}) is within twice the output's resolution "
                        f"{st.resolution:g}{unit}")
    if st.salib_total is not None and np.all(np.isfinite(st.salib_total)):
        diff = np.abs(st.total - st.salib_total)
        worst = int(np.argmax(diff - np.maximum(st.salib_total_conf, CONVERGED_INDEX)))
        if diff[worst] > max(st.salib_total_conf[worst], CONVERGED_INDEX):
            problems.append(f"the total index of {st.parameters[worst]} is {st.total[worst]:.3f} by the expansion, "
                            f"{st.salib_total[worst]:.3f} ± {st.salib_total_conf[worst]:.3f} by SALib")
    summary = (f"{st.name}: mean {st.mean:.5g}{unit}, sd {st.sd:.3g}{unit}, order {st.order} on {st.n_used} runs, "
               f"leave-one-out error {100 * st.loo_error:.2g} % of the variance")
    if n_bad:
        st.status = "partial"
        problems.insert(0, f"{n_bad} of {st.n_runs} runs without a value are left out (the statistics are those of "
                           "the others)")
    elif problems:
        st.status = "unconverged"
    else:
        st.status = "ok"
    st.message = f"{st.status}: {summary}" + ("; " + "; ".join(problems + st.notes) if problems or st.notes else "")
