"""
A sweep on a local Dask cluster
===============================

A sweep runs one simulation per speed, in parallel on Dask: a local cluster over the cores, an
existing cluster (``railhunt sweep --scheduler tcp://host:8786``), or in-process
(``scheduler="serial"``). Every finished run is saved as it ends, so an interrupted sweep resumes
where it stopped; the result does not depend on where a run was computed. See :doc:`/sweeps`.

Here the paper's wagon runs for 8 s at three speeds on a two-worker local cluster (the command's
sweep runs 25 s per speed, ``railhunt sweep --speeds 1:57:1``; 8 s is enough for the 5 mm
perturbation to die out at 10 m/s and to grow into the flange cycle at 30 and 40 m/s). A script that starts worker processes
keeps its work under ``if __name__ == "__main__":``, since each new worker process imports the
script's module.
"""
# %%
import tempfile

import railhunt
from railhunt.dynamics.sweep import local_cluster
from railhunt.studies.speed_sweep import limit_cycles

SPEEDS = [10.0, 30.0, 40.0]
if __name__ == "__main__":
    model = railhunt.load_model()        # the Y25; a name or a description file gives another vehicle
    out = tempfile.mkdtemp(prefix="railhunt-sweep-")
    with local_cluster(n_workers=2) as client:
        sweep = limit_cycles(model, SPEEDS, duration=8.0, scheduler=client, out_dir=out)
    print(sweep.status, "-", sweep.message)

# %%
# The combined result is an xarray Dataset, one entry per speed; lengths in m, as each
# variable's ``units`` attribute says.
if __name__ == "__main__":
    osc = sweep.dataset["oscillation"]
    print(osc.attrs.get("units"), osc.sel(body="wheelset1").values)

# %%
# A second call with the same arguments loads the saved runs instead of computing them.
if __name__ == "__main__":
    again = limit_cycles(model, SPEEDS, duration=8.0, scheduler="serial", out_dir=out)
    print("recomputed:", again.recomputed)

# %%
# The amplitudes against speed (the paper's Fig. 11 from three runs).
if __name__ == "__main__":
    fig = sweep.plot()
