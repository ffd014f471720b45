"""``DIR/figures/*.png``: what a campaign's table looks like, for people.

- ``success_<key>.png`` for each ``--randomize`` key: the success rate per bin of the drawn
  value (%, with each bin's 95% Wilson interval and its ``successes/trials``), against the
  overall rate and its interval;
- ``success_by_fault.png`` when there are faults (or nothing randomized): the same per fault;
- ``peak_force.png``: histogram of the peak measured |F| (N) by outcome, the true peak's
  outline in simulation, the mission's force limit;
- ``duration.png``: histogram of the run's duration (s of run time) by outcome, p50 and p90.

matplotlib is imported here only, when the figures are written (never at start-up), and
draws with its Agg canvas (no display, no global pyplot state).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from executive.campaign.results import percentiles, wilson_interval

OK_COLOUR, FAILED_COLOUR, BAND_COLOUR = "#2e7d32", "#c62828", "#1565c0"
SIZE_IN, DPI = (7.5, 4.4), 100
MAX_BINS = 10
UNITS = {"n": "N", "nm": "N·m", "s": "s", "ms": "ms", "us": "µs", "m": "m", "mm": "mm", "deg": "deg", "rad": "rad",
         "mps": "m/s", "mps2": "m/s²", "hz": "Hz", "npm": "N/m", "pct": "%"}
"""Unit of a key from its name's last ``_suffix`` (the project's naming rule)."""


@dataclass(frozen=True)
class Plot:
    """One written figure: its file (relative to DIR), title and a one-line caption."""

    file: str
    title: str
    caption: str


def unit_of(key: str) -> str | None:
    """``open_cover.touch.params.force_threshold_n`` -> ``N``; None without a known suffix."""
    tail = key.rsplit(".", 1)[-1]
    return UNITS.get(tail.rsplit("_", 1)[-1]) if "_" in tail else None


def axis_label(key: str) -> str:
    unit = unit_of(key)
    return f"{key} ({unit})" if unit else f"{key} (no unit)"


def _figure(title: str, xlabel: str, ylabel: str) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=SIZE_IN, dpi=DPI)
    fig.subplots_adjust(left=0.09, right=0.98, top=0.93, bottom=0.12)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_title(title, fontsize=11)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    return fig, ax


def _overall(ax: Any, ok: int, n: int) -> None:
    """The overall rate and its Wilson interval as a line and a band (%)."""
    low, high = wilson_interval(ok, n)
    ax.axhspan(100 * low, 100 * high, color=BAND_COLOUR, alpha=0.12,
               label=f"overall 95% Wilson interval {100 * low:.1f}-{100 * high:.1f} %")
    rate = 100 * ok / max(n, 1)
    ax.axhline(rate, color=BAND_COLOUR, lw=1.2, label=f"overall {ok}/{n} = {rate:.1f} %")


def _rate_bars(ax: Any, positions: Sequence[float], widths: Sequence[float] | float,
               counts: Sequence[tuple[int, int]], label: str = "success rate per bin (95% Wilson)") -> None:
    """Bars of each group's rate (%) with Wilson error bars and ``k/n`` above them."""
    rates = [100 * k / n if n else 0.0 for k, n in counts]
    bounds = [wilson_interval(k, n) for k, n in counts]
    # clamped: at k = n (or 0) the interval's end equals the rate up to float rounding
    err = [[max(0.0, r - 100 * lo) for r, (lo, _) in zip(rates, bounds)],
           [max(0.0, 100 * hi - r) for r, (_, hi) in zip(rates, bounds)]]
    ax.bar(positions, rates, width=widths, color=OK_COLOUR, alpha=0.75, edgecolor="black", lw=0.5, label=label)
    ax.errorbar(positions, rates, yerr=err, fmt="_", color="black", ecolor="black", markersize=12, capsize=3, lw=1)
    for x, (k, n), (_, hi) in zip(positions, counts, bounds):
        ax.annotate(f"{k}/{n}", (x, 100 * hi), textcoords="offset points", xytext=(0, 3), ha="center", fontsize=8)
    ax.set_ylim(0, 112)


def _legend_below(fig: Any, ax: Any, bottom: float = 0.24) -> None:
    """The legend in one row under the axis (never over a bar or its ``k/n``)."""
    fig.subplots_adjust(bottom=bottom)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12 if bottom < 0.3 else -0.2), ncol=3, fontsize=8,
              frameon=False)


def _bins(values: list[float], integer: bool) -> list[float]:
    """Bin edges: one per integer value when they are few, else up to :data:`MAX_BINS` equal bins."""
    lo, hi = min(values), max(values)
    if integer and hi - lo < MAX_BINS:
        return [v - 0.5 for v in range(int(lo), int(hi) + 2)]
    if hi == lo:
        return [lo - 0.5, hi + 0.5]
    n = max(1, min(MAX_BINS, round(math.sqrt(len(values)))))
    return [lo + (hi - lo) * i / n for i in range(n + 1)]


def success_against(path: Path, key: str, xs: list[Any], ok: list[bool], integer: bool) -> bool:
    """Write the success rate of the trials against the drawn value of ``key``; False when no
    trial has a value."""
    pairs = [(float(x), o) for x, o in zip(xs, ok) if x is not None]
    if not pairs:
        return False
    edges = _bins([x for x, _ in pairs], integer)
    counts = []
    for i in range(len(edges) - 1):
        last = i == len(edges) - 2
        inside = [o for x, o in pairs if edges[i] <= x < edges[i + 1] or (last and x == edges[i + 1])]
        counts.append((sum(inside), len(inside)))
    keep = [i for i, (_, n) in enumerate(counts) if n]
    centres = [(edges[i] + edges[i + 1]) / 2 for i in keep]
    fig, ax = _figure(f"success rate against {key}", axis_label(key), "trials that succeeded (%)")
    _overall(ax, sum(o for _, o in pairs), len(pairs))
    _rate_bars(ax, centres, [0.9 * (edges[i + 1] - edges[i]) for i in keep], [counts[i] for i in keep])
    if integer:
        from matplotlib.ticker import MaxNLocator

        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    _legend_below(fig, ax)
    fig.savefig(path)
    return True


def success_by_fault(path: Path, faults: list[Any], ok: list[bool]) -> None:
    """Write the success rate per fault label (``no fault`` for the trials without one)."""
    labels = sorted({str(f or "") for f in faults})
    counts = [(sum(o for f, o in zip(faults, ok) if str(f or "") == lab),
               sum(1 for f in faults if str(f or "") == lab)) for lab in labels]
    fig, ax = _figure("success rate by fault", "fault injected", "trials that succeeded (%)")
    _overall(ax, sum(ok), len(ok))
    _rate_bars(ax, list(range(len(labels))), 0.6, counts, "success rate per fault (95% Wilson)")
    many = len(labels) > 3
    ax.set_xticks(range(len(labels)), [_short(lab or "no fault") for lab in labels], rotation=20 if many else 0,
                  ha="right" if many else "center", fontsize=8)
    _legend_below(fig, ax, 0.34 if many else 0.24)
    fig.savefig(path)


def _short(text: str, n: int = 40) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."


def histogram(path: Path, title: str, xlabel: str, values: list[Any], ok: list[bool],
              marks: Sequence[tuple[float, str, str]] = (), outline: tuple[list[Any], str] | None = None) -> bool:
    """A histogram of ``values`` stacked by outcome; ``marks``: vertical lines (x, label,
    colour), each drawn only when it lies within twice the data's span (else named in the
    legend as off the scale, so the bars keep their resolution); ``outline``: another series
    drawn as a step outline. False when no value."""
    import numpy as np
    from matplotlib.ticker import MaxNLocator

    good = [float(v) for v, o in zip(values, ok) if v is not None and o]
    bad = [float(v) for v, o in zip(values, ok) if v is not None and not o]
    extra = [float(v) for v in (outline[0] if outline else []) if v is not None]
    everything = good + bad + extra
    if not everything:
        return False
    edges = np.histogram_bin_edges(everything, bins=min(30, max(5, round(math.sqrt(len(everything))) * 2)))
    fig, ax = _figure(title, xlabel, "trials")
    ax.hist([good, bad], bins=edges, stacked=True, color=[OK_COLOUR, FAILED_COLOUR], edgecolor="black", lw=0.4,
            label=[f"succeeded ({len(good)})", f"failed ({len(bad)})"])
    if outline and extra:
        ax.hist(extra, bins=edges, histtype="step", color="black", lw=1.5, label=outline[1])
    lo, hi = float(edges[0]), float(edges[-1])
    for x, label, colour in marks:
        if lo - (hi - lo) <= x <= hi + (hi - lo):
            ax.axvline(x, color=colour, ls="--", lw=1.2, label=label)
        else:
            ax.plot([], [], " ", label=f"{label} (off the scale)")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.legend(fontsize=8, framealpha=0.9)
    fig.savefig(path)
    return True


def _safe_name(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "_", key).strip("_") or "value"


def write_figures(folder: str | Path, columns: dict[str, list[Any]], value_keys: Sequence[str],
                  integer_keys: Sequence[str] = (), force_limit_n: float | None = None) -> list[Plot]:
    """Write every figure of the typed ``columns`` (:func:`executive.campaign.table.typed_columns`)
    into ``folder`` (created). Returns what was written, in report order. Raises OSError."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    ok = [code == 0 for code in columns.get("exit_code", [])]
    plots: list[Plot] = []
    for key in value_keys:
        name = f"success_{_safe_name(key)}.png"
        if success_against(out / name, key, columns.get(key, []), ok, key in integer_keys):
            plots.append(Plot(name, f"Success rate against {key}", "bars: each bin's rate with its 95% Wilson "
                              "interval and successes/trials; band: the whole campaign's"))
    faults = columns.get("fault", [])
    if ok and (not value_keys or any(faults)):
        success_by_fault(out / "success_by_fault.png", faults, ok)
        plots.append(Plot("success_by_fault.png", "Success rate by fault", "each fault's rate with its 95% Wilson "
                          "interval and successes/trials"))
    limit = [(force_limit_n, f"force limit {force_limit_n:g} N", "black")] if force_limit_n else []
    true_peak = columns.get("peak_true_force_n", [])
    if histogram(out / "peak_force.png", "Peak measured force per trial", "peak |F| over the run (N)",
                 columns.get("peak_force_n", []), ok, limit, (true_peak, "true peak |F| (simulation)")
                 if any(v is not None for v in true_peak) else None):
        plots.append(Plot("peak_force.png", "Peak force", "the largest |F| of the measured wrench in each trial"))
    durations = columns.get("sim_time_s", [])
    q = percentiles([float(v) for v in durations if v is not None], (50, 90))
    marks = [(q[k], f"{k} {q[k]:.2f} s", c) for k, c in (("p50", "#6a1b9a"), ("p90", "#ef6c00")) if k in q]
    if histogram(out / "duration.png", "Duration of the trials", "run time of the mission (s; simulated in "
                 "simulation)", durations, ok, marks):
        plots.append(Plot("duration.png", "Duration", "run time from start to end state, by outcome"))
    return plots
