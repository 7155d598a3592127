"""railhunt.studies — the studies of a vehicle: one run, hunting and critical speeds, the seed's
parameter studies, sensitivity, chaos, the branch of hunting cycles, running safety.

They build on the model-independent machinery of :mod:`railhunt.dynamics` and on the vehicle
models of :mod:`railhunt.vehicle`; their figures are drawn by :mod:`railhunt.plots`.
"""
