"""What a run's status says of its end, for every study and figure that reads runs (no imports: any layer may use it)."""

#: Statuses of a simulation that reached its end: "ok", and "warning", a run whose automatic
#: step's accuracy is not shown (its message says so). Any other status is a run that stopped
#: early (derailed, unloaded a wheel, diverged): its motion is not a result at its speed.
REACHED_END = ("ok", "warning")


def reached_end(status) -> bool:
    """Whether a run with ``status`` (a str, or a numpy string) reached its end (:data:`REACHED_END`)."""
    return str(status) in REACHED_END
