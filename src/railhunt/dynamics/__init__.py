"""railhunt.dynamics — model-independent stability machinery.

Every analysis takes plain callables, so that a study of a vehicle (:mod:`railhunt.studies`, a
higher layer) is a thin wrapper that supplies them:

==========================  ==================================================================
function                    what the study supplies
==========================  ==================================================================
``run_sweep``               ``task(value, **kw) -> xarray.Dataset``: one run at one speed
                            (module-level, picklable, deterministic)
``ramp_saddle_node``        ``simulate_ramp(rate) -> (t, speed, y[, status])``: settle, then ramp
``bisect_saddle_node``      ``has_limit_cycle(speed) -> bool``: constant-speed run from the cycle
``jacobian``                the model's ``rhs(t, x, dxdt, args)`` and the equilibrium state
``linear_critical_speed``   ``jacobian_of_speed(V) -> (n, n) array``
``dominant_frequency``      a uniformly sampled coordinate (t, y)
``largest_lyapunov``        ``step(t, x, dt) -> x_next`` (one fixed step of the solver)
``lyapunov_rk4``            the compiled ``rhs(t, x, dxdt, args)`` (whole loop compiled, RK4)
``poincare_section``        a sampled trajectory (t, x[:, n])
``classify_motion``         amplitude, λ_max and section points in one unit
``bifurcation_diagram``     ``run(speed, x0) -> (t, y[, status])`` and labelled starts
``track_edge``              ``flow(x0, duration) -> (t, x)`` and ``upper(x0) -> bool``: which
                            attractor a run from x0 ends on
==========================  ==================================================================

Reference systems with known answers (for tests and for trying an analysis) are in
:mod:`railhunt.dynamics.systems`. Results are dataclasses with ``status``, ``message``,
``to_xarray()`` and ``plot()`` (drawn by :mod:`railhunt.plots.dynamics`).
"""
from railhunt.lazy import lazy_names

#: Module → the public names it defines, imported on first use: a command that needs one
#: analysis does not import the others' scipy, xarray and dask.
_MODULES = {
    "bifurcation": ("BifurcationDiagram", "attractor_levels", "bifurcation_diagram", "local_maxima"),
    "chaos": ("LyapunovResult", "MotionClass", "PoincareSection", "classify_motion",
              "count_distinct_points", "largest_lyapunov", "lyapunov_rk4", "poincare_section", "rk4_step"),
    "edge": ("EdgeTrack", "track_edge"),
    "linear": ("EigenAnalysis", "LinearStabilityResult", "eigen_analysis", "jacobian",
               "linear_critical_speed", "track_eigenvalues"),
    "ramp": ("BisectionResult", "RampResult", "RampRun", "bisect_saddle_node", "detect_transition",
             "envelope", "ramp_saddle_node"),
    "spectrum": ("DominantFrequency", "dominant_frequency", "klingel_frequency"),
    "sweep": ("SweepResult", "run_key", "run_path", "run_sweep"),
}
__getattr__, __all__ = lazy_names(__name__, _MODULES)
