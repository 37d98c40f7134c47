"""KPI table and plots of a downshift or charging run, from the canonical table of :mod:`wetclutch.kpis`.

Plots are PNG files (matplotlib's Agg canvas, no pyplot) with time on the x axis, units on every
axis and the shift phases shaded. matplotlib is imported by the first plot, not with this module
(0.4 s of the command's start, also when it writes no plots); each figure is drawn once, on
fixed margins, with its legends beside the axes (no layout pass, no search for a free corner:
docs/performance.md).
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from cosim.output.result_files import replacing

from . import kpis as kpi_module

PHASE_COLOURS = {0: "#fde0dd", 1: "#e0ecf4", 2: "#f7fcb9", 3: "#e5f5e0", 4: "#efedf5"}
PHASE_LABELS = kpi_module.PHASES
_CUTOFF = kpi_module.JERK_FILTER_CUTOFF_HZ
#: what happens in each phase (MODEL.md section 6), for the key of every figure
PHASE_MEANINGS = {0: "pre-fill", 1: "clutch disengagement", 2: "free phase, piston travel", 3: "brake engagement",
                  4: "pressure to system pressure"}


def _flatten(prefix: str, value, out: list) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}", v, out)
    else:
        out.append((prefix, value))


def format_kpi_table(values: Mapping, reference: Mapping | None = None) -> str:
    """A plain-text table of KPIs (nested keys flattened with '.'); with ``reference``
    a second column and the difference (:mod:`wetclutch.kpi_compare`: relative, or absolute
    where the reference is zero or ideally zero)."""
    rows: list[tuple[str, object]] = []
    for key, value in values.items():
        _flatten(key, value, rows)
    ref_rows = {}
    if reference is not None:
        tmp: list = []
        for key, value in reference.items():
            _flatten(key, value, tmp)
        ref_rows = dict(tmp)
    width = max(len(k) for k, _ in rows)

    def fmt(v):
        return f"{v:.6g}" if isinstance(v, float) else str(v)

    if reference is None:
        lines = [f"{'KPI':<{width}}  value", f"{'-' * width}  {'-' * 14}"]
        lines += [f"{k:<{width}}  {fmt(v)}" for k, v in rows]
    else:
        from .kpi_compare import LEGEND, difference       # relative, or absolute near zero
        lines = [f"{'KPI':<{width}}  {'value':>14}  {'reference':>14}  {'difference':>13}",
                 f"{'-' * width}  {'-' * 14}  {'-' * 14}  {'-' * 13}"]
        for k, v in rows:
            r = ref_rows.get(k)
            lines.append(f"{k:<{width}}  {fmt(v):>14}  {fmt(r):>14}  {difference(k, v, r):>13}")
        lines.append(LEGEND)
    return "\n".join(lines)


def _phase_runs(phase: np.ndarray) -> list[tuple[int, int, int]]:
    """(code, first row, last row) of each run of one phase code."""
    codes = np.rint(phase).astype(int)
    starts = np.flatnonzero(np.r_[True, codes[1:] != codes[:-1]])
    ends = np.r_[starts[1:], len(codes) - 1]
    return [(int(codes[s]), int(s), int(e)) for s, e in zip(starts, ends)]


def shade_phases(ax, t: np.ndarray, phase: np.ndarray | None, letters: bool = True) -> list[int]:
    """Shade the phases of ``phase`` (codes of :data:`PHASE_LABELS`) against ``t`` [s] in
    :data:`PHASE_COLOURS`, with their letters above the axes (``letters``); returns the codes shown."""
    if phase is None or not len(t):
        return []
    from matplotlib.collections import PolyCollection
    runs = _phase_runs(phase)
    # one collection of bands (x in data, y in axes coordinates) rather than an axvspan each
    ax.add_collection(PolyCollection([[(t[s], 0), (t[e], 0), (t[e], 1), (t[s], 1)] for _, s, e in runs],
                                     facecolors=[PHASE_COLOURS.get(c, "#f0f0f0") for c, _, _ in runs],
                                     linewidths=0, zorder=0, transform=ax.get_xaxis_transform()), autolim=False)
    shown = []
    for c, s, e in runs:
        if letters:
            ax.text(0.5 * (t[s] + t[e]), 1.01, PHASE_LABELS.get(c, "?"), transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=8)
        if c not in shown:
            shown.append(c)
    return sorted(shown)


def phase_key(fig, codes: Sequence[int], y: float) -> None:
    """The key of the shaded phases across the foot of ``fig`` at height ``y`` (figure fraction): each
    phase's letter and what happens in it (MODEL.md section 6) on its shading colour, in equal slots
    (plain texts: a legend's layout would cost 40 ms a figure)."""
    if not codes:
        return
    fig.text(0.01, y, "controller\nphases:", fontsize=7, va="bottom", ha="left")
    slot = 0.92 / len(codes)
    for i, c in enumerate(codes):
        fig.text(0.075 + i * slot, y, f"({PHASE_LABELS.get(c, '?')}) {PHASE_MEANINGS.get(c, '')}", fontsize=7.5,
                 va="bottom", ha="left", bbox={"facecolor": PHASE_COLOURS.get(c, "#f0f0f0"), "edgecolor": "none",
                                               "pad": 2.0})


#: figure margins [in]: left (y labels), right (the legends beside the axes), top (title and
#: phase labels), bottom (x label), the phase key below it, and the height of one panel
_LEFT, _RIGHT, _TOP, _BOTTOM, _KEY, _PANEL = 0.85, 1.95, 0.6, 0.5, 0.25, 2.1
_WIDTH = 10.0


def _figure(t, phase, panels: Sequence[tuple], title: str, path: Path):
    """One PNG of ``panels`` (y label, curves (label, y, style)[, options]) against ``t`` [s], phases
    shaded and explained in a key at the foot; each curve named in a legend beside its panel. Option
    ``symlog``: a symmetric log y axis, linear within +- that value; ``legend``: the legend's title."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    key = _KEY if phase is not None else 0.0
    height = _TOP + _BOTTOM + key + _PANEL * len(panels)
    fig = Figure(figsize=(_WIDTH, height))
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=_LEFT / _WIDTH, right=1 - _RIGHT / _WIDTH, top=1 - _TOP / height,
                        bottom=(_BOTTOM + key) / height, hspace=0.25)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)
    codes: list[int] = []
    for i, (ax, (ylabel, curves, *options)) in enumerate(zip(axes[:, 0], panels)):
        codes = shade_phases(ax, t, phase, letters=i == 0) or codes
        opts = options[0] if options else {}
        if "symlog" in opts:
            from matplotlib.ticker import FuncFormatter, NullLocator
            ax.set_yscale("symlog", linthresh=opts["symlog"])
            ax.yaxis.set_minor_locator(NullLocator())      # decades only: minor ticks would be dozens of artists
            # plain numbers (100, 10, ..., -100): the default 10^n labels would start mathtext's parser (0.2 s)
            ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        for label, y, style in curves:
            ax.plot(t if style.get("t") is None else style["t"], y, label=label,
                    **{k: v for k, v in style.items() if k != "t"})
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  title=opts.get("legend"), title_fontsize=7.5)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title, y=1 - 0.12 / height)
    phase_key(fig, codes, 0.08 / height)
    with replacing(path) as fh:           # whole, never through a link, named in the manifest
        fig.savefig(fh, format="png", dpi=110, pil_kwargs={"compress_level": 1})
    return path


def _jerk_kpi_lines(t0: float, kpis: Mapping | None) -> list[tuple[str, np.ndarray, dict]]:
    """The jerk KPIs as lines at +- their value over the time they are taken on (docs/kpis.md):
    the primary one before brake lock, the one with the lock up to 0.1 s after it."""
    if not kpis or kpis.get("shift_duration_s") is None:
        return []
    t_lock, lines = kpis["shift_duration_s"], []
    for key, until, what, style in (("peak_jerk_filtered_m_s3", t_lock, "primary KPI\n(max |j_f| before lock)",
                                     {"ls": "--"}),
                                    ("peak_jerk_with_lock_m_s3", t_lock + 0.1, "max |j_f| to\nlock + 0.1 s",
                                     {"ls": ":"})):
        peak = kpis.get(key)
        if peak is not None:
            lines.append((f"{what}: {peak:#.3g}", np.array([peak, peak, np.nan, -peak, -peak]),
                          {"t": np.array([t0, until, np.nan, t0, until]), "color": "k", "lw": 0.9, **style}))
    return lines


def plot_downshift(table: Mapping[str, np.ndarray], out_dir: str | Path, title: str = "downshift",
                   kpis: Mapping | None = None) -> list[Path]:
    """The downshift plots of the issue list: duty, pressures, piston, torques, speeds,
    friction work, acceleration and jerk; phases shaded; with the run's ``kpis``, the jerk KPIs
    marked on the filtered jerk. Returns the files written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = np.asarray(table["time"])
    ph = np.asarray(table["phase"]) if "phase" in table else None
    jt = kpi_module.jerk_traces(t, table["vehicle_acceleration"])
    files = [
        _figure(t, ph, [("duty cycle [1]", [("duty", table["duty_cycle"], {})])],
                f"{title}: valve duty cycle", out / "duty_cycle.png"),
        _figure(t, ph, [("pressure [MPa]", [("chamber p_c", table["chamber_pressure"] / 1e6, {}),
                                            ("supply p_s", table["supply_pressure"] / 1e6, {})])],
                f"{title}: chamber and supply pressure", out / "pressures.png"),
        _figure(t, ph, [("piston position [mm]", [("x_c", table["piston_position"] * 1e3, {}),
                                                  ("reference x*", table["ref_piston_position"] * 1e3,
                                                   {"ls": "--"})]),
                        ("piston velocity [mm/s]", [("v_c", table["piston_velocity"] * 1e3, {}),
                                                    ("reference v*", table["ref_piston_velocity"] * 1e3,
                                                     {"ls": "--"})])],
                f"{title}: piston", out / "piston.png"),
        _figure(t, ph, [("torque [N.m]", [("clutch T_cl", table["clutch_torque"], {}),
                                          ("brake T_br", table["brake_torque"], {}),
                                          ("motor T_m", table["motor_torque"], {}),
                                          ("output T_out", table["output_torque"], {})])],
                f"{title}: torques", out / "torques.png"),
        _figure(t, ph, [("speed [rad/s]", [("motor", table["motor_speed"], {}),
                                           ("motor reference", table["ref_motor_speed"], {"ls": "--"}),
                                           ("output shaft", table["output_speed"], {}),
                                           ("ring", table["ring_speed"], {})])],
                f"{title}: speeds", out / "speeds.png"),
        _figure(t, ph, [("friction work [J]", [("clutch W_cl", table["clutch_work"], {}),
                                               ("brake W_br", table["brake_work"], {}),
                                               ("sum", table["clutch_work"] + table["brake_work"],
                                                {"ls": "--", "color": "k"})])],
                f"{title}: friction work", out / "friction_work.png"),
        _figure(t, ph, [("acceleration [m/s2]", [("a", table["vehicle_acceleration"], {}),
                                                 (f"a, {_CUTOFF:g} Hz low-pass", jt["acceleration_filtered"],
                                                  {"t": jt["time"]})]),
                        ("filtered jerk j_f [m/s3]", [(f"j_f: jerk of the {_CUTOFF:g} Hz\nlow-pass a",
                                                       jt["jerk_filtered"], {"t": jt["time"]}),
                                                      *_jerk_kpi_lines(float(jt["time"][0]), kpis)])],
                f"{title}: vehicle acceleration and jerk", out / "acceleration_jerk.png"),
    ]
    return files


#: the signals :func:`plot_overlay` compares: canonical name -> (label, unit shown, scale from SI)
OVERLAY_SIGNALS = {
    "motor_speed": ("motor speed", "rad/s", 1.0), "output_speed": ("output shaft speed", "rad/s", 1.0),
    "ring_speed": ("ring speed", "rad/s", 1.0), "chamber_pressure": ("chamber pressure", "MPa", 1e-6),
    "supply_pressure": ("supply pressure", "MPa", 1e-6), "piston_position": ("piston position", "mm", 1e3),
    "piston_velocity": ("piston velocity", "mm/s", 1e3), "clutch_torque": ("clutch torque", "N.m", 1.0),
    "brake_torque": ("brake torque", "N.m", 1.0), "output_torque": ("output torque", "N.m", 1.0),
    "motor_torque": ("motor torque", "N.m", 1.0), "vehicle_acceleration": ("vehicle acceleration", "m/s2", 1.0),
    "duty_cycle": ("duty cycle", "1", 1.0)}
#: how many of them the overlay shows
OVERLAY_COUNT = 4


def differences(table: Mapping[str, np.ndarray], reference: Mapping[str, np.ndarray]) -> dict[str, dict]:
    """Per signal of :data:`OVERLAY_SIGNALS` in both tables: the run minus the reference (interpolated
    at the run's rows) over the time both cover, ``{"time", "difference"}`` in SI units, its ``max``
    (largest magnitude) and ``score``, its RMS over the reference's range (dimensionless); most different first."""
    t, tr = np.asarray(table["time"]), np.asarray(reference["time"])
    m = t <= min(t[-1], tr[-1])
    out = {}
    for name in OVERLAY_SIGNALS:
        if name not in table or name not in reference:
            continue
        ref = np.asarray(reference[name], dtype=float)
        diff = np.asarray(table[name], dtype=float)[m] - np.interp(t[m], tr, ref)
        span = float(np.ptp(ref)) or 1.0
        out[name] = {"time": t[m], "difference": diff, "max": float(diff[np.argmax(np.abs(diff))]),
                     "score": float(np.sqrt(np.mean(diff ** 2)) / span), "range": span}
    return dict(sorted(out.items(), key=lambda kv: -kv[1]["score"]))


def plot_overlay(table: Mapping[str, np.ndarray], reference: Mapping[str, np.ndarray], out_dir: str | Path,
                 label: str = "co-simulation", reference_label: str = "monolithic",
                 count: int = OVERLAY_COUNT) -> Path:
    """One figure overlaying a run on the reference: the ``count`` signals of :data:`OVERLAY_SIGNALS`
    that differ most (RMS of run minus reference over the reference's range), each on the reference,
    and a last panel of their differences (run minus reference) in % of the reference's range, on a
    symmetric log scale (linear within +-0.1 %): a step a sample early and a small offset both show."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t, tr = np.asarray(table["time"]), np.asarray(reference["time"])
    ph = np.asarray(reference["phase"]) if "phase" in reference else None
    diffs = list(differences(table, reference).items())[:count]
    panels, lines = [], []
    for name, d in diffs:
        what, unit, scale = OVERLAY_SIGNALS[name]
        panels.append((f"{what} [{unit}]", [
            (reference_label, np.asarray(reference[name]) * scale, {"t": tr, "lw": 2.5, "alpha": 0.6}),
            (label, np.asarray(table[name]) * scale, {"t": t, "lw": 1.0})]))
        lines.append((f"{what}\nlargest {d['max'] * scale:+.3g} {unit}", 100 * d["difference"] / d["range"],
                      {"t": d["time"], "lw": 1.0}))
    panels.append(("difference [%]", lines, {"symlog": 0.1, "legend": f"{label} - {reference_label}\n"
                                                                        f"in % of the {reference_label} range"}))
    return _figure(tr, ph, panels, f"{label} against the {reference_label} reference: the {len(diffs)} signals "
                   "that differ most (RMS difference over range)", out / "overlay.png")


def write_page(folder: str | Path, title: str, kpi_text: str, *, reference_table: Mapping | None = None,
               columns: Mapping[str, str | tuple] | None = None, visible: Sequence[str] = (), series=None) -> Path:
    """``report.html`` of a run (:func:`cosim.output.report_page.write_report`): the KPI table ``kpi_text`` (the
    console's, :func:`format_kpi_table`) and, with ``reference_table`` (canonical signals, ``time`` [s])
    and ``columns`` (canonical signal -> recorded column, as :func:`wetclutch.signals.cosim_columns`;
    summed columns are left out), the reference drawn under each recorded column it has."""
    from cosim.output.report_page import write_report
    overlays = {}
    if reference_table is not None and columns:
        tr = np.asarray(reference_table["time"])
        overlays = {col: (tr, np.asarray(reference_table[name])) for name, col in columns.items()
                    if isinstance(col, str) and name in reference_table}
    heading = "KPIs against the monolithic reference" if reference_table is not None else "KPIs"
    return write_report(folder, title=title, sections=[(heading, kpi_text)], overlays=overlays,
                        overlay_label="monolithic reference", visible=visible, series=series)


def plot_charging(table: Mapping[str, np.ndarray], out_dir: str | Path,
                  reference: Mapping[str, np.ndarray] | None = None, label: str = "co-simulation",
                  reference_label: str = "monolithic") -> list[Path]:
    """The step test: pressures, piston position and velocity against time; with ``reference`` (the
    monolithic charging run's table) each curve drawn on the reference's."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = np.asarray(table["time"])

    def curves(pairs, scale):
        drawn = []
        for i, (name, what) in enumerate(pairs):
            if reference is not None:
                drawn.append((f"{what}, {reference_label}", np.asarray(reference[name]) * scale,
                              {"t": np.asarray(reference["time"]), "lw": 3.0, "alpha": 0.35, "color": f"C{i}"}))
            drawn.append((f"{what}, {label}" if reference is not None else what, np.asarray(table[name]) * scale,
                          {"lw": 1.0, "color": f"C{i}"}))
        return drawn

    title = "charging step test (duty 1 from rest)" + (f": {label} on the {reference_label} reference"
                                                       if reference is not None else "")
    return [_figure(t, None, [("pressure [MPa]", curves([("chamber_pressure", "chamber p_c"),
                                                          ("supply_pressure", "supply p_s")], 1e-6)),
                              ("piston position [mm]", curves([("piston_position", "x_c")], 1e3)),
                              ("piston velocity [mm/s]", curves([("piston_velocity", "v_c")], 1e3))],
                    title, out / "charging.png")]
