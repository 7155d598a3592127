"""Figures of the independent DYTSI Cooperrider reference (``tests/reference/cooperrider_dytsi.py``).

Cross-checks for railhunt's assembled Cooperrider car; slow (plain Python, ~0.5 ms per right-hand
side), so not part of the tests. Run from the repository root:

    .venv/bin/python benchmarks/cooperrider_reference.py critical            # ~10 s
    .venv/bin/python benchmarks/cooperrider_reference.py transient           # MODEL.md §7, 40 m/s, 10 s
    .venv/bin/python benchmarks/cooperrider_reference.py cycle --speed 115 --duration 30 --window 5 --save c115.npz
    .venv/bin/python benchmarks/cooperrider_reference.py cycle --speed 90 --duration 15 --window 5 --start c115.npz

Measured on this machine (one process, nice 10), recorded as the cross-check figures:

* ``critical``: v_c = 109.01 m/s linearised at the settled static state (108.99 m/s at the all-zero
  state), 4.694 Hz, λ = 0.00023 + 29.496i 1/s; dominant body frame2 (|y|: frame2 1, wheelset3 0.78,
  wheelset4 0.73, frame1 0.72, wheelset1 0.55, wheelset2 0.52, car body 0.03). ~2 s.
* ``transient`` (40 m/s, 10 s, BDF): decays. max |y| over 1–2 s: wheelset1 0.228 mm, frame1 0.210 mm;
  over 9–10 s: wheelset1 4.0e-3 mm, frame1 3.8e-3 mm; at 10 s wheelset1 y = 1.6e-3 mm, frame1
  1.7e-3 mm. The last seconds oscillate at 1.80 Hz and halve each second: the least-damped lateral
  eigenvalue at 40 m/s is −0.690 + 11.254i 1/s (1.79 Hz). 106 s wall, 169 343 right-hand sides.
* ``cycle --speed 115 --duration 30`` (from the large perturbation): a limit cycle, 5.723 Hz; half
  peak-to-peak over the last 5 s [mm]: wheelset1 4.440, wheelset2 4.267, wheelset3 4.784,
  wheelset4 4.663, frame1 8.246, frame2 8.723, car body 0.537; means −0.22 mm (bogie 1) and +0.21 to
  +0.28 mm (bogie 2): this cycle is not mirror-symmetric. 487 s wall.
* ``cycle --speed 90 --duration 15 --start`` (the 115 m/s end state): a limit cycle below the linear
  critical speed, 5.085 Hz; wheelset1 6.319 mm, frame1 10.169 mm, wheelset3 6.777 mm, frame2
  10.841 mm, car body 0.454 mm (still creeping up by ~1e-3 mm per 5 s). 289 s wall.

``transient``: MODEL.md §7 (inputTransient-Cooperrider.xml): all states 0 except wheelset 1
y = 1e-4 m and wheelset 3 y = 8e-3 m, 10 s at 40 m/s; scipy BDF, rtol 1e-6, atol 1e-8.
``cycle``: from a large lateral perturbation (every wheelset y = 6 mm, the frames 4 mm, the leading
wheelsets yawed 2 mrad), or from the last state of an earlier ``--save`` (``--start``), to a limit cycle; amplitudes are half the peak-to-peak of the last
``--window`` seconds, frequency from the upward zero crossings of wheelset 1 y in that window.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from reference.cooperrider_dytsi import STATE_NAMES, CooperriderDytsi, Derailment  # noqa: E402

I = {n: i for i, n in enumerate(STATE_NAMES)}
WATCH = ("wheelset1_y", "frame1_y", "wheelset3_y", "frame2_y", "carbody_y")


def integrate(model, x0, speed, duration, method, rtol, atol, dt_out=0.01):
    """solve_ivp on the reference right-hand side, Jacobian by its central differences."""
    t_eval = np.arange(0.0, duration + 0.5 * dt_out, dt_out)
    t0 = time.perf_counter()
    try:
        sol = solve_ivp(lambda t, x: model.rhs(x, speed), (0.0, duration), x0, method=method,
                        t_eval=t_eval, rtol=rtol, atol=atol, jac=lambda t, x: model.jacobian(x, speed))
        status = sol.message
    except Derailment as exc:
        return None, f"derailed: {exc}", time.perf_counter() - t0
    return sol, status, time.perf_counter() - t0


def window_stats(sol, window):
    """Half peak-to-peak and mean of the watched states over the last ``window`` seconds."""
    sel = sol.t >= sol.t[-1] - window
    out = {}
    for n in WATCH:
        s = sol.y[I[n], sel]
        out[n] = (0.5 * (s.max() - s.min()), s.mean())
    y = sol.y[I["wheelset1_y"], sel] - sol.y[I["wheelset1_y"], sel].mean()
    t = sol.t[sel]
    up = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    tc = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    freq = (len(tc) - 1) / (tc[-1] - tc[0]) if len(tc) > 2 else float("nan")
    return out, freq


def report(sol, status, wall, window):
    print(f"solver: {status}; wall {wall:.1f} s; nfev {sol.nfev}, njev {sol.njev}")
    stats, freq = window_stats(sol, window)
    print(f"last {window:g} s: half peak-to-peak (mean) [mm]:")
    for n, (amp, mean) in stats.items():
        print(f"  {n:14s} {1e3 * amp:9.4f}  ({1e3 * mean:+.4f})")
    print(f"  frequency of wheelset1_y: {freq:.4f} Hz")
    for t in (1.0, 2.0, 5.0, 10.0, sol.t[-1]):
        k = np.searchsorted(sol.t, t - 1e-9)
        if k < len(sol.t):
            sel = (sol.t > t - 1.0) & (sol.t <= t + 1e-9)
            a = 0.5 * np.ptp(sol.y[I["wheelset1_y"], sel])
            f = 0.5 * np.ptp(sol.y[I["frame1_y"], sel])
            print(f"  t ≤ {t:5.2f} s (last 1 s): wheelset1 {1e3 * a:.4e} mm, frame1 {1e3 * f:.4e} mm")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("critical", "transient", "cycle"))
    ap.add_argument("--speed", type=float, default=None)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--window", type=float, default=2.0)
    ap.add_argument("--method", default="BDF")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=1e-8)
    ap.add_argument("--save", default=None, help="write t and the states to this .npz")
    ap.add_argument("--start", default=None, help="cycle: start from the last state of this --save file")
    args = ap.parse_args()
    model = CooperriderDytsi()
    if args.what == "critical":
        t0 = time.perf_counter()
        for at in ("static", "zero"):
            r = model.linear_critical_speed(100.0, 110.0, at=at)
            print(f"linearised at the {at} state: v_c = {r.speed:.3f} m/s (bracket {r.bracket[0]:.4f}–"
                  f"{r.bracket[1]:.4f}), {r.frequency:.4f} Hz, λ = {r.eigenvalue:.5g}, "
                  f"dominant body {r.dominant_body}")
            print("  |y| per body: " + ", ".join(f"{b} {a:.3f}" for b, a in r.lateral_amplitudes.items()))
            print("  |ψ| per body: " + ", ".join(f"{b} {a:.3f}" for b, a in r.yaw_amplitudes.items()))
        lam, _ = model.eigenvalues(r.speed, block="vertical")
        k = np.argmax(lam.real)
        print(f"vertical block at v_c: largest Re λ = {lam[k]:.5g} ({abs(lam[k].imag) / 2 / np.pi:.3f} Hz)")
        print(f"wall {time.perf_counter() - t0:.1f} s")
        return
    x0 = np.zeros(66)
    if args.what == "transient":
        speed = args.speed or 40.0
        duration = args.duration or 10.0
        x0[I["wheelset1_y"]] = 1e-4
        x0[I["wheelset3_y"]] = 8e-3
    else:
        speed = args.speed or 115.0
        duration = args.duration or 20.0
        for w in range(1, 5):
            x0[I[f"wheelset{w}_y"]] = 6e-3
        x0[I["frame1_y"]] = x0[I["frame2_y"]] = 4e-3
        x0[I["wheelset1_yaw"]] = x0[I["wheelset3_yaw"]] = 2e-3
        if args.start:
            x0 = np.load(args.start)["x"][:, -1]
    print(f"{args.what}: {speed} m/s, {duration} s, {args.method} rtol {args.rtol:g} atol {args.atol:g}")
    sol, status, wall = integrate(model, x0, speed, duration, args.method, args.rtol, args.atol)
    if sol is None:
        print(status)
        return
    if args.save:
        np.savez_compressed(args.save, t=sol.t, x=sol.y, names=np.array(STATE_NAMES), speed=speed)
    report(sol, status, wall, args.window)


if __name__ == "__main__":
    main()
