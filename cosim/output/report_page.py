"""``report.html``: one self-contained page of a run, written beside its other result files.

The page is made from what the run wrote into its results folder: ``run.json`` (status, the run
settings with the origin of each, the tolerances, warnings, the error) and the time series
(``timeseries.parquet``, else ``timeseries.csv``: :func:`cosim.read_timeseries`). Every recorded
numeric variable is a trace against time in one zoomable plotly figure; the legend selects them
(click: show or hide, double-click: that one alone), and the y axis names the unit of the traces
shown. plotly.js is inlined (``include_plotlyjs=True``), so the page opens offline and fetches
nothing; plotly's mode bar has no links out.

Long series are reduced for the page, never in the files: a trace of more than :data:`MAX_POINTS`
rows keeps, of each of ``MAX_POINTS / 2`` consecutive blocks of rows, the row with the smallest and
the row with the largest value (so every peak and step stays), plus the first and the last row;
the page says so, with the number of rows shown and recorded.

A caller adds what only it knows (``wetclutch`` its KPI table against the reference and the
reference's traces) through ``sections`` and ``overlays``; this module knows no application.
``cosim run`` writes the page for every system (``--no-report`` skips it).
"""
from __future__ import annotations

import base64
import html
import json
import os
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .result_files import write_whole

__all__ = ["REPORT_FILE", "MAX_POINTS", "write_report", "reduced_indices"]

REPORT_FILE = "report.html"
#: the most points of one trace on the page (two per block of rows: its minimum and its maximum)
MAX_POINTS = 2000

#: sets the y-axis title to the unit(s) of the traces shown, whenever the legend changes them
_UNITS_SCRIPT = """
var gd = document.getElementById('{plot_id}');
function shownUnits() {
  var seen = [];
  gd.data.forEach(function (t) {
    if (t.visible === true && t.meta && seen.indexOf(t.meta.unit) < 0) { seen.push(t.meta.unit); }
  });
  return seen;
}
function titleUnits() {
  var u = shownUnits();
  var text = u.length === 0 ? 'no variable shown: pick one in the legend' :
             u.length === 1 ? 'value [' + (u[0] || '1') + ']' : 'values in ' + u.map(function (x) {
               return '[' + (x || '1') + ']'; }).join(', ');
  if (gd.layout.yaxis.title.text !== text) { Plotly.relayout(gd, {'yaxis.title.text': text}); }
}
gd.on('plotly_restyle', titleUnits);
titleUnits();
"""

_STYLE = """
body { font-family: sans-serif; margin: 1.5em; max-width: 1400px; color: #222; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.4em; }
table { border-collapse: collapse; font-size: 0.9em; }
td, th { border: 1px solid #ccc; padding: 2px 8px; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
pre { background: #f7f7f7; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
.note { color: #555; font-size: 0.9em; }
.failed { color: #b00; font-weight: bold; }
"""


def reduced_indices(y: np.ndarray, max_points: int = MAX_POINTS) -> np.ndarray:
    """The rows of ``y`` shown on the page, in order: all when there are at most ``max_points``, else
    the first and last row and, of each of ``max_points // 2`` consecutive blocks, the rows of its
    smallest and of its largest value (NaN ignored)."""
    n = len(y)
    if n <= max_points:
        return np.arange(n)
    blocks = max(max_points // 2, 1)
    size = -(-n // blocks)                               # rows per block, the last one shorter
    padded = np.full(blocks * size, np.nan)
    padded[:n] = y
    grid = padded.reshape(blocks, size)
    finite = np.isfinite(grid)
    lo = np.argmin(np.where(finite, grid, np.inf), axis=1)
    hi = np.argmax(np.where(finite, grid, -np.inf), axis=1)
    base = np.arange(blocks) * size
    idx = np.concatenate(([0, n - 1], base + lo, base + hi))
    return np.unique(idx[idx < n])


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (dict, list)):
        return html.escape(json.dumps(value, default=str))
    return html.escape("-" if value is None else str(value))


def _table(head: Sequence[str], rows: Sequence[Sequence]) -> str:
    out = ["<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{_cell(v)}</td>" for v in row) + "</tr>" for row in rows]
    return "\n".join(out) + "</table>"


def _record_html(record: Mapping) -> str:
    """The run record: its plain entries, the settings and tolerances with their origins, the
    parameters, warnings and the error."""
    parts = []
    plain = [(k, v) for k, v in record.items() if not isinstance(v, (dict, list)) and k not in ("source",)]
    if record.get("source"):
        plain.insert(0, ("source", record["source"]))
    parts.append("<h2>Run</h2>" + _table(("entry", "value"), plain))
    if isinstance(record.get("settings"), dict):
        rows = [(k, s.get("value"), s.get("origin")) for k, s in record["settings"].items() if isinstance(s, dict)]
        parts.append("<h2>Settings and their origins</h2>" + _table(("setting", "value", "origin"), rows))
    if isinstance(record.get("tolerances"), dict) and record["tolerances"]:
        rows = [(k, s.get("tolerance"), s.get("origin")) for k, s in record["tolerances"].items()]
        parts.append("<h2>Tolerances</h2>" + _table(("component", "tolerance", "origin"), rows))
    for key in ("parameters", "overrides"):
        if isinstance(record.get(key), dict) and record[key]:
            parts.append(f"<h2>{key.capitalize()}</h2>" + _table(("name", "value"), list(record[key].items())))
    warnings = [w for k in ("warnings", "accuracy_warnings") for w in record.get(k) or []]
    if warnings:
        parts.append("<h2>Warnings</h2><ul>" + "".join(f"<li>{html.escape(str(w))}</li>" for w in warnings)
                     + "</ul>")
    if record.get("error"):
        err = record["error"]
        message = err.get("message", err) if isinstance(err, dict) else err
        parts.append(f"<h2>Error</h2><p class='failed'>{html.escape(str(message))}</p>")
    return "\n".join(parts)


def _typed(values: np.ndarray, dtype=np.float64) -> dict:
    """A plotly.js typed array (``{"dtype", "bdata"}``: the values' bytes in base64, as plotly.py
    writes numpy arrays): a quarter of the size of the numbers as JSON text, decoded by plotly.js."""
    a = np.ascontiguousarray(values, dtype=dtype)
    return {"dtype": {np.dtype(np.float64): "f8", np.dtype(np.float32): "f4"}[a.dtype],
            "bdata": base64.b64encode(a.tobytes()).decode("ascii")}


def _traces(series, overlays: Mapping[str, tuple[np.ndarray, np.ndarray]], overlay_label: str,
            visible: Sequence[str], max_points: int):
    """The plotly traces (one per numeric column, then its overlay) and (rows shown, rows recorded)."""
    from plotly.colors import qualitative
    palette = qualitative.Plotly
    t = np.asarray(series.time, dtype=float)
    names = [c for c in series.columns[1:] if c not in series.values]
    shown_rows = 0
    traces = []
    for i, name in enumerate(names):
        colour = palette[i % len(palette)]
        y = np.asarray(series[name], dtype=float)
        idx = reduced_indices(y, max_points)
        shown_rows = max(shown_rows, len(idx))
        unit = series.units.get(name, "")
        on = True if name in visible else "legendonly"
        traces.append({"type": "scatter", "x": _typed(t[idx]), "y": _typed(y[idx], np.float32),
                       "name": f"{name} [{unit or '1'}]", "legendgroup": name, "visible": on, "mode": "lines",
                       "line": {"width": 1.3, "color": colour}, "meta": {"unit": unit}})
        if name in overlays:
            tr, yr = (np.asarray(a, dtype=float) for a in overlays[name])
            ridx = reduced_indices(yr, max_points)
            traces.append({"type": "scatter", "x": _typed(tr[ridx]), "y": _typed(yr[ridx], np.float32),
                           "name": f"{name}, {overlay_label}", "legendgroup": name, "visible": on, "mode": "lines",
                           "line": {"width": 3, "dash": "dot", "color": colour}, "opacity": 0.5,
                           "meta": {"unit": unit}})
    return traces, shown_rows, len(t)


def _figure_html(series, title: str, overlays, overlay_label: str, visible, max_points: int) -> tuple[str, str]:
    """(the figure's div with plotly.js inlined, the note on what the plot shows)."""
    import plotly.io as pio
    from plotly.offline import get_plotlyjs_version
    visible = list(visible) or [c for c in series.columns[1:] if c not in series.values][:1]
    traces, shown, recorded = _traces(series, overlays, overlay_label, visible, max_points)
    layout = {"title": {"text": title}, "height": 620, "hovermode": "x unified",
              "template": pio.templates["plotly_white"].to_plotly_json(),
              "xaxis": {"title": {"text": "time [s]"}, "rangeslider": {"visible": True}},
              "yaxis": {"title": {"text": "value"}, "exponentformat": "e"},
              "legend": {"title": {"text": "variables (click: show/hide, double-click: alone)"},
                         "groupclick": "togglegroup"},
              "margin": {"l": 70, "r": 20, "t": 60, "b": 40}}
    # a plain figure dict, not validated by plotly.graph_objects (0.15 s of the command for 50 traces):
    # the tests render it in Chromium
    div = pio.to_html({"data": traces, "layout": layout}, validate=False, include_plotlyjs=True, full_html=False,
                      post_script=_UNITS_SCRIPT,
                      config={"displaylogo": False, "showSendToCloud": False, "responsive": True})
    reduced = (f"Each trace shows at most {max_points} of its {recorded} rows ({shown} shown here): of each "
               f"block of {-(-recorded // max(max_points // 2, 1))} rows, the smallest and the largest value, "
               f"so every peak stays, but zooming in shows no more detail than that; the time series files "
               f"hold every row." if shown < recorded else f"Every one of the {recorded} rows is shown.")
    plotted = len(series.columns) - 1 - len(series.values)
    note = (f"{plotted} of the {len(series.columns) - 1} recorded variables"
            f"{' (text and binary columns are not plotted)' if series.values else ''}. {reduced} "
            f"Drag to zoom, double-click to zoom out. plotly.js {get_plotlyjs_version()} is inside this page, "
            "which fetches nothing from the network.")
    return div, note


def write_report(folder: str | os.PathLike, *, title: str | None = None,
                 sections: Sequence[tuple[str, str]] = (),
                 overlays: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
                 overlay_label: str = "reference", visible: Sequence[str] = (),
                 max_points: int = MAX_POINTS, series=None) -> Path:
    """Write ``folder/report.html`` from the folder's ``run.json`` and time series; return its path.

    ==============  ===========================================================================
    title           the page's heading (default: the system's name from run.json and its status)
    sections        ``(heading, preformatted text)`` shown above the plot, e.g. a KPI table
    overlays        ``{column: (time [s], values)}``: a second trace drawn under that column's, in
                    the column's unit, e.g. a reference run's (toggled with it)
    overlay_label   what the overlays are (in their legend entries)
    visible         the columns shown when the page opens (default: the first)
    max_points      the most points of one trace on the page (module docstring)
    series          the run's :class:`cosim.TimeSeries` when it is in memory (default: read from
                    the folder's files)
    ==============  ===========================================================================

    A folder without a time series (a run that failed before its first row) gets the page without
    the plot. Raises OSError when the file cannot be written.
    """
    from ..observer.recorder import read_timeseries
    folder = Path(folder)
    record_file = folder / "run.json"
    record = json.loads(record_file.read_text()) if record_file.is_file() else {}
    status = record.get("status", "unknown")
    heading = title or f"{record.get('system') or record.get('scenario') or folder.name}: {status}"
    if series is None:
        try:
            series = read_timeseries(folder)
        except FileNotFoundError:
            series = None
    body = [f"<h1>{html.escape(heading)}</h1>",
            f"<p class='note'>Results folder {html.escape(str(folder.resolve()))}; status "
            f"<span class='{'failed' if status in ('failed', 'error') else ''}'>{html.escape(str(status))}</span>.</p>"]
    for head, text in sections:
        body.append(f"<h2>{html.escape(head)}</h2><pre>{html.escape(text)}</pre>")
    if series is not None and len(series) and len(series.columns) > 1:
        div, note = _figure_html(series, "recorded variables against time", dict(overlays or {}), overlay_label,
                                 visible, max_points)
        body += ["<h2>Time series</h2>", f"<p class='note'>{html.escape(note)}</p>", div]
    else:
        body.append("<h2>Time series</h2><p>No rows were recorded.</p>")
    body.append(_record_html(record))
    page = ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            f"<title>{html.escape(heading)}</title><style>{_STYLE}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")
    path = folder / REPORT_FILE
    write_whole(path, page)          # whole, never through a link, named in the manifest
    return path
