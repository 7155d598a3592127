"""The railhunt report of any vehicle: every study on its model, beside the seed's numbers for the seed's wagon (report.md, report.html).

:func:`build_report` and :data:`SEED` are imported on first use: the command line reads the light
:mod:`railhunt.report.sections` without the analyses behind the report.
"""

__all__ = ["SEED", "build_report"]


def __getattr__(name):
    if name == "build_report":
        from railhunt.report import builder

        return builder.build_report
    if name in __all__:
        from railhunt.report import seed

        return getattr(seed, name)
    raise AttributeError(f"module 'railhunt.report' has no attribute {name!r}")
