"""The report's page, for every vehicle: its sections and result, markdown tables and figures, the
HTML page, the header's provenance and the running-safety paragraph. The builder that runs the
sections on a vehicle is :mod:`railhunt.report.builder`; the seed paper's numbers, shown beside the
seed's wagon, are :mod:`railhunt.report.seed`.
"""
from __future__ import annotations

import html
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from railhunt.text import speed_range


@dataclass
class Section:
    title: str
    text: list = field(default_factory=list)        # markdown paragraphs
    figures: list = field(default_factory=list)     # (file name, caption)
    tables: list = field(default_factory=list)      # (header, rows)
    wall_s: float = 0.0
    error: str = ""
    key: str = ""                                   # its key in report.sections.SECTIONS


@dataclass
class ReportResult:
    out_dir: Path
    sections: list
    numbers: dict
    wall_s: float
    status: str = "ok"
    message: str = ""
    quick: bool = False
    complete: bool = True           # every section was asked for
    params_file: object = None
    bands: dict = None              # quantity → studies.bands.Band (railhunt report --bands)


def _fmt(v, digits=2, unit=""):
    if v is None:
        return "—"
    if isinstance(v, (tuple, list)):
        return "–".join(_fmt(x, digits) for x in v) + (f" {unit}" if unit else "")
    if isinstance(v, str):
        return v
    if not np.isfinite(v):
        return "—"
    return f"{v:.{digits}f}" + (f" {unit}" if unit else "")


def _ranges(speeds, kinds, which):
    """Contiguous speed ranges [m/s] where ``kinds`` equals ``which``."""
    out, start = [], None
    for v, k in zip(list(speeds) + [None], list(kinds) + [None]):
        if k == which and start is None:
            start = prev = v
        elif k == which:
            prev = v
        elif start is not None:
            out.append((start, prev))
            start = None
    return out


#: The vehicle categories of Prud'homme's α (``[vehicle] category``), in words.
CATEGORY_WORDS = {"freight": "freight wagon", "passenger": "passenger vehicle", "locomotive": "locomotive"}


def safety_text(sf: dict) -> str:
    """The running-safety figures of a run (``SimulationResult.safety``) and how they are defined."""
    window = "over the last 5 s" if sf.get("window_s") else "over the run"
    return (f"Running safety {window}: largest Y/Q {sf['y_over_q_max']:.2f} (2 m mean {sf['y_over_q_2m_max']:.2f}) "
            f"against Nadal's limit {sf['nadal_limit']:.2f} (flange angle γ = {sf['flange_angle_deg']:.1f}°, the "
            f"largest contact angle of the contact table; μ = {sf['nadal_mu']:g}, the friction coefficient behind "
            f"EN 14363's limit of 1.2 at 70°); largest |ΣY| per axle as a 2 m sliding mean "
            f"{1e-3 * sf['track_shifting_force_2m_max_N']:.1f} kN against Prud'homme's limit "
            f"α(10 + 2Q0/3) = {1e-3 * sf['prudhomme_limit_N']:.1f} kN (EN 14363, UIC 518; α = {sf['prudhomme_alpha']:g} "
            f"for a {CATEGORY_WORDS.get(sf.get('vehicle_category'), 'vehicle')}, Q0 = {1e-3 * sf['static_wheel_load_N']:.1f} kN the static wheel force); bogie-frame "
            f"lateral acceleration up to {sf['bogie_lateral_acceleration_max_m_s2']:.2f} m/s², carbody "
            f"{sf['carbody_lateral_acceleration_max_m_s2']:.2f} m/s² (centres of mass, unfiltered). Y is the force of "
            "the rail on the wheel, positive towards the left rail; Y/Q is counted positive when the rail pushes the "
            "wheel towards the track centre, and only where the wheel carries at least 5 % of its static load."
            + "".join(f" Note: {n}." for n in sf.get("notes", ())))


def _speed_ranges(ranges) -> str:
    return ", ".join(speed_range(a, b) for a, b in ranges) if ranges else "none"


def _md_cell(value) -> str:
    return str(value).replace("|", "\\|").replace("\n", " ")


def _md_table(header, rows) -> list[str]:
    lines = ["| " + " | ".join(_md_cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in rows]
    return lines + [""]


def _md_figure(name: str, caption: str) -> list[str]:
    alt = caption.replace("\\", "\\\\").replace("[", "\\[").replace("]", "\\]")
    return [f"![{alt}](<{name}>)", "", f"*{caption}*", ""]


def provenance(params_file=None, description=None) -> list[tuple[str, str]]:
    """(label, value) of a report's header: version, date, commit (only inside a git checkout of
    railhunt, with "+ local changes" when the tree is dirty) and the parameter file of the Y25 or,
    with ``description``, the description file of another vehicle."""
    import datetime
    import subprocess

    from railhunt import __version__

    rows = [("railhunt", __version__),
            ("date", datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z").strip())]
    here = Path(__file__).resolve().parent
    try:
        git = lambda *a: subprocess.run(["git", "-C", str(here), *a], capture_output=True, text=True,  # noqa: E731
                                        timeout=10)
        head = git("rev-parse", "--short=12", "HEAD")
        if head.returncode == 0 and head.stdout.strip():
            dirty = git("status", "--porcelain", "--untracked-files=no").stdout.strip()
            rows.append(("commit", head.stdout.strip() + (" + local changes" if dirty else "")))
    except (OSError, subprocess.SubprocessError):
        pass                      # no git: the commit is left out
    if description is not None:
        rows.append(("description", str(description)))
        return rows
    rows.append(("parameter file", str(Path(params_file).resolve()) if params_file
                 else "embedded default (railhunt/data/y25_empty.toml)"))
    return rows


_CSS = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.4}"
        "table{border-collapse:collapse;font-size:0.85em;margin:1em 0}td,th{border:1px solid #bbb;padding:2px 6px}"
        "img{max-width:100%;height:auto}pre{overflow-x:auto;background:#f6f6f6;padding:0.5em}")


def _html(md_text: str, title: str = "railhunt report") -> str:
    """A self-contained HTML page from the report's markdown (CommonMark and tables, by markdown-it-py)."""
    from markdown_it import MarkdownIt

    body = MarkdownIt("commonmark").enable("table").render(md_text)
    return (f"<!doctype html>\n<html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{_CSS}</style></head><body>\n{body}</body></html>\n")
