"""The report page: one self-contained `report.html` beside a command's Markdown reports.

It holds the reports (rendered from the same Markdown files the command writes, so the tables, the
paper's numbers beside the measured ones and the winners are those of summary.md / compare.md /
report.md), the figures embedded in the page (PNG or SVG; PDF figures are linked, browsers do not
show them inline), the configuration that made the results and the versions of the software.
"""

from __future__ import annotations

import base64
import html
import json
import platform
from collections.abc import Sequence
from datetime import datetime, timezone
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import markdown

from .._atomic import write_file

PAGE = "report.html"
VERSIONED = ("nnsmc", "numpy", "numba", "matplotlib", "mujoco", "pandas")
MEDIA_TYPES = {".png": "image/png", ".svg": "image/svg+xml"}
STYLE = """
body { font-family: system-ui, sans-serif; max-width: 78rem; margin: 2rem auto; padding: 0 1rem; color: #222; }
h1 { font-size: 1.6rem; } h2 { font-size: 1.25rem; margin-top: 2rem; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.85rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.5rem; text-align: left; vertical-align: top; }
th { background: #f3f3f3; } tr:nth-child(even) td { background: #fafafa; }
figure { margin: 1rem 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.85rem; color: #555; } pre { background: #f6f6f6; padding: 0.8rem; overflow-x: auto; }
.meta { color: #555; font-size: 0.85rem; }
"""


def software_versions() -> dict[str, str]:
    """Python and the versions of the packages the results depend on."""
    found = {"python": platform.python_version(), "platform": platform.platform()}
    for name in VERSIONED:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = "not installed"
    return found


def _figure(path: Path, base: Path) -> str:
    caption = html.escape(path.stem.replace("_", " "))
    media = MEDIA_TYPES.get(path.suffix)
    if media is None:
        link = html.escape(path.relative_to(base).as_posix())
        return f'<figure><figcaption><a href="{link}">{caption} ({path.suffix[1:]})</a></figcaption></figure>'
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f'<figure><img src="data:{media};base64,{data}" alt="{caption}">'
            f"<figcaption>{caption}</figcaption></figure>")


def write_report_page(out: Path, *, title: str, reports: Sequence[Path], figures: Sequence[Path],
                      configuration: Any) -> Path:
    """Write out/report.html from the Markdown `reports`, the `figures` (files under out) and the
    JSON-able `configuration`; returns its path."""
    sections = [markdown.markdown(path.read_text(), extensions=["tables"]) for path in reports]
    written = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    versions = software_versions()
    version_rows = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in versions.items())
    body = [f"<h1>{html.escape(title)}</h1>",
            f'<p class="meta">Written {written} by nnsmc {html.escape(versions["nnsmc"])}; the result files, '
            f"summaries and figures are in this folder.</p>",
            *sections,
            "<h2>Figures</h2>", *(_figure(path, out) for path in figures),
            "<h2>Configuration</h2>",
            f"<pre>{html.escape(json.dumps(configuration, indent=2, default=str))}</pre>",
            "<h2>Software</h2>", f"<table>{version_rows}</table>"]
    page = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head>\n<body>\n"
            + "\n".join(body) + "\n</body></html>\n")
    path = out / PAGE
    return write_file(path, page)
