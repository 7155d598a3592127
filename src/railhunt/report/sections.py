"""The report's sections and its measured wall times: what ``railhunt report --help`` quotes and
``--sections`` checks, kept apart from :mod:`railhunt.report.builder` so that the command line can
read them without importing the analyses (it imports nothing but the error class)."""
from __future__ import annotations

from railhunt.errors import RailhuntInputError

#: The report's sections, in order: key (``--sections``) → title. One set for every vehicle
#: (:mod:`railhunt.report.builder`); the run's title names its speeds.
SECTIONS = {"contact": "Contact geometry", "critical": "Critical speeds", "sweep": "Limit cycles versus speed",
            "frequency": "Frequency versus speed", "bifurcation": "Bifurcation diagram",
            "continuation": "Branch of cycles (continuation)",
            "chaos": "Chaos and divergence", "kclear": "Impact stiffness",
            "sensitivity": "Sensitivity to the assumptions",
            "assessment": "Running stability and safety on track (EN 14363)", "run": "A run at the report speeds"}
#: Sections that need another section's result.
REQUIRES = {"frequency": ("sweep",), "continuation": ("critical",)}
#: Former names of sections, still accepted by ``--sections``.
ALIASES = {"run25": "run"}


def report_sections(sections=None, valid=None, requires=None) -> set:
    """The section keys to run: all of ``valid`` (default :data:`SECTIONS`) by default; unknown
    names are an input error that lists the valid ones; a section that needs another's result brings
    it in (``requires``, default :data:`REQUIRES` for the default sections)."""
    if valid is None:
        valid, requires = SECTIONS, REQUIRES if requires is None else requires
    requires = requires or {}
    if sections is None:
        return set(valid)
    names = [ALIASES.get(str(s).strip(), str(s).strip()) for s in sections if str(s).strip()]
    unknown = [n for n in names if n not in valid]
    if unknown or not names:
        what = f"unknown report section(s) {', '.join(repr(n) for n in unknown)}" if unknown else "no report section given"
        raise RailhuntInputError(f"{what}; valid sections: {', '.join(valid)}")
    wanted = set(names)
    for n in names:
        wanted.update(requires.get(n, ()))
    return wanted
