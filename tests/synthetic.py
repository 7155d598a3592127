"""Small synthetic result objects for tests of tables and figures (no simulation runs)."""
import numpy as np

from railhunt.studies.simulate import SimulationResult
from railhunt.vehicle import layout as L
from railhunt.vehicle.parameters import load_parameters
from reference.y25_handwritten import carbody_map


def run(t, lateral=None, speed=25.0, lateral_force=None, vertical_force=25e3, status="ok",
        message="ok: synthetic", flange_angle_deg=70.0):
    """A SimulationResult with given lateral motions (body → y(t) [m]), wheel forces Y (n, 8) [N] and Q,
    and a constant speed or a speed history [m/s]. Velocities are the exact derivatives when
    ``lateral`` gives (y, dy/dt) pairs, else central differences."""
    t = np.asarray(t, dtype=float)
    n = t.size
    p = load_parameters()
    states = np.zeros((n, L.n_state(p.contact.formulation)))
    for body, y in (lateral or {}).items():
        y, yd = y if isinstance(y, tuple) else (y, np.gradient(y, t))
        k = L.ws(int(body[-1]) - 1, 1) if body.startswith("wheelset") else L.bogie(int(body[-1]) - 1, 0)
        states[:, k], states[:, L.N_DOF + k] = y, yd
    aux = np.zeros((n, L.N_AUX))
    spd = np.broadcast_to(np.asarray(speed, dtype=float), (n,))
    aux[:, L.AUX_SPEED] = spd
    iq, iy = L.WHEEL_AUX.index("vertical_force"), L.WHEEL_AUX.index("lateral_force")
    static_aux = np.zeros(L.N_AUX)
    for w in range(8):
        base = L.AUX_WHEEL + w * L.AUX_PER_WHEEL
        aux[:, base + iq] = np.broadcast_to(vertical_force, (n, 8))[:, w] if np.ndim(vertical_force) else vertical_force
        aux[:, base + iy] = 0.0 if lateral_force is None else np.asarray(lateral_force)[:, w]
        static_aux[base + iq] = vertical_force if np.ndim(vertical_force) == 0 else float(np.mean(vertical_force))
    return SimulationResult(t=t, states=states, aux=aux, status=status, message=message,
                            speed_t=np.array([t[0]]) if np.ndim(speed) == 0 else np.array([t[0], t[-1]]),
                            speed_v=np.array([float(spd[0])]) if np.ndim(speed) == 0 else np.array([spd[0], spd[-1]]),
                            static_state=np.zeros(states.shape[1]), static_aux=static_aux, params=p, method="rk4",
                            options={"dt": 5e-5}, wall_s=1.0, tmat=carbody_map(p),
                            flange_angle=np.radians(flange_angle_deg))
