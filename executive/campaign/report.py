"""``DIR/report.html``: one self-contained page a person reads after a campaign.

The summary (success rate, 95% Wilson interval, counts), failures by state and by reason,
per-fault safe endings, duration percentiles, the figures (inlined as base64 PNG, so the page
opens anywhere without the folder) and a table of the failed trials with a link to each kept
recording and the exact ``rerun FILE`` and ``chargehand inspect FILE`` commands. No script, no
network. Every string that comes from the trials or the configuration is escaped
(``html.escape``): failure reasons are exception texts.
"""

from __future__ import annotations

import base64
import html
import os
import shlex
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from executive.campaign.figures import Plot, write_figures
from executive.campaign.results import ResultsDir
from executive.campaign.table import typed_columns

MAX_FAILED_ROWS = 500
"""Failed trials listed at most (the rest are in trials.csv / trials.parquet)."""
STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1200px; color: #222; padding: 0 1em; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { font-size: 1.2em; margin-top: 1.6em;
  border-bottom: 1px solid #ccc; padding-bottom: 0.2em; }
.rate { font-size: 1.35em; margin: 0.6em 0; } .muted { color: #666; font-size: 0.9em; }
.ok { color: #2e7d32; } .bad { color: #c62828; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f3f3f3; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
code { background: #f5f5f5; padding: 0.05em 0.3em; border-radius: 3px; font-size: 0.9em; }
.figures { display: grid; grid-template-columns: repeat(auto-fill, minmax(520px, 1fr)); gap: 1em; }
figure { margin: 0; } figure img { width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #555; }
table.trials { width: 100%; } tr.rec td { border-top: none; background: #fafafa; font-size: 0.85em; }
tr.rec code { word-break: break-all; }
"""


def esc(value: Any) -> str:
    """Any value as escaped HTML text (quotes included)."""
    return html.escape("" if value is None else str(value), quote=True)


def _table(head: Sequence[str], rows: Sequence[Sequence[Any]], numeric: Sequence[int] = ()) -> str:
    if not rows:
        return '<p class="muted">none</p>'
    cells = "".join(f"<th>{esc(h)}</th>" for h in head)
    body = "".join("<tr>" + "".join(f'<td class="num">{esc(v)}</td>' if i in numeric else f"<td>{esc(v)}</td>"
                                    for i, v in enumerate(r)) + "</tr>\n" for r in rows)
    return f"<table><tr>{cells}</tr>\n{body}</table>"


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def _summary(s: dict[str, Any]) -> str:
    low, high = s["wilson95"]
    cls = "ok" if s["succeeded"] == s["runs"] else "bad"
    lines = [f'<p class="rate"><b class="{cls}">{s["succeeded"]} of {s["runs"]} trials succeeded</b> '
             f'({_pct(s["success_rate"])}; 95% Wilson interval {_pct(low)} to {_pct(high)})</p>',
             f'<p>{s["runs"] - s["succeeded"]} failed; {s["asked"]} trials planned; wall time of this run '
             f'{esc(s.get("wall_time_s", "?"))} s.</p>']
    if s.get("interrupted") or s.get("unfinished_seeds"):
        seeds = ", ".join(map(str, s.get("unfinished_seeds", [])[:50]))
        lines.append(f'<p class="bad">Interrupted: seeds not finished: {esc(seeds)}</p>')
    return "\n".join(lines)


def _config(config: dict[str, Any]) -> str:
    rows = [(k, " ".join(map(str, v)) if isinstance(v, list) else v) for k, v in config.items()]
    return _table(("setting", "value"), [(k, v if v not in ("", None) else "-") for k, v in rows])


def _percentile_rows(s: dict[str, Any]) -> list[tuple[str, Any, Any, Any]]:
    out = []
    for key, label in (("sim_time_s", "run time of the mission (s)"), ("trial_wall_time_s", "wall time per trial (s)")):
        q = s.get(key) or {}
        if q:
            out.append((label, q.get("p50", ""), q.get("p90", ""), q.get("p99", "")))
    return out


def _figures(folder: Path, plots: Sequence[Plot]) -> str:
    if not plots:
        return '<p class="muted">no figures (no trial finished)</p>'
    parts = []
    for p in plots:
        data = base64.b64encode((folder / p.file).read_bytes()).decode("ascii")
        parts.append(f'<figure><img src="data:image/png;base64,{data}" alt="{esc(p.title)}" title="{esc(p.file)}">'
                     f"<figcaption><b>{esc(p.title)}</b>: {esc(p.caption)} (<code>{esc(p.file)}</code>)"
                     "</figcaption></figure>")
    return '<div class="figures">' + "\n".join(parts) + "</div>"


def _recording_cell(folder: Path, rrd: Path | None) -> str:
    if rrd is None or not rrd.exists():
        return '<span class="muted">not kept</span>'
    try:
        href = Path(os.path.relpath(rrd.resolve(), folder.resolve())).as_posix()
    except ValueError:  # another drive
        href = rrd.resolve().as_uri()
    quoted = shlex.quote(str(rrd.resolve()))
    return (f'recording <a href="{esc(href)}">{esc(rrd.name)}</a>: view <code>rerun {esc(quoted)}</code>, '
            f"summarise <code>chargehand inspect {esc(quoted)}</code>")


def _failed(folder: Path, rows: Sequence[dict[str, Any]], value_keys: Sequence[str],
            rrd_of: Callable[[dict[str, Any]], Path | None]) -> str:
    failed = sorted((r for r in rows if int(r.get("exit_code", 1)) != 0),
                    key=lambda r: (str(r.get("fault", "")), int(r.get("seed", 0))))
    if not failed:
        return '<p class="ok">no trial failed</p>'
    head = ["seed", "fault", *value_keys, "outcome", "exit", "failing state", "reason", "safe"]
    body = []
    for r in failed[:MAX_FAILED_ROWS]:
        cells = [r.get("seed"), r.get("fault") or "-", *(_value(r.get(k)) for k in value_keys), r.get("outcome"),
                 r.get("exit_code"), r.get("failed_state") or "-", r.get("failure") or "-", r.get("safe")]
        tds = "".join(f"<td>{esc(v)}</td>" for v in cells)
        body.append(f'<tr id="seed-{esc(r.get("seed"))}">{tds}</tr>\n<tr class="rec"><td colspan="{len(head)}">'
                    f"{_recording_cell(folder, rrd_of(r))}</td></tr>")
    more = (f'<p class="muted">{len(failed) - MAX_FAILED_ROWS} more failed trials in trials.csv</p>'
            if len(failed) > MAX_FAILED_ROWS else "")
    return ('<table class="trials"><tr>' + "".join(f"<th>{esc(h)}</th>" for h in head) + "</tr>\n"
            + "\n".join(body) + "</table>" + more)


def _value(value: Any) -> Any:
    """A drawn value shortened for reading (4 significant digits; the files keep all)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return value
    return f"{number:.4g}"


def render(folder: str | Path, summary: dict[str, Any], rows: Sequence[dict[str, Any]], plots: Sequence[Plot],
           config: dict[str, Any], value_keys: Sequence[str], rrd_of: Callable[[dict[str, Any]], Path | None],
           title: str = "campaign") -> str:
    """The page's HTML. ``summary``: :func:`executive.campaign.results.summarize` plus
    ``wall_time_s``, ``interrupted``, ``unfinished_seeds``; ``rows``: the finished trials;
    ``plots``: figures already written in ``folder``; ``rrd_of``: a trial's recording path."""
    folder = Path(folder)
    by_state = [(k, v) for k, v in summary.get("failures_by_state", {}).items()]
    by_reason = [(k, v) for k, v in summary.get("failures_by_reason", {}).items()]
    faults = [(f, c["trials"], c["safe"], c["succeeded"]) for f, c in summary.get("faults", {}).items()]
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    files = " ".join(f'<a href="{n}">{n}</a>' for n in ("trials.csv", "trials.parquet", "summary.json",
                                                         "campaign.json"))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>chargehand campaign: {esc(title)}</title>
<style>{STYLE}</style></head>
<body>
<h1>Campaign: {esc(title)}</h1>
<p class="muted">{esc(config.get("mission", ""))}; written {stamp}; files: {files}</p>
<h2>Summary</h2>
{_summary(summary)}
{_config(config)}
<h2>Failures by state</h2>
{_table(("failing state", "trials"), by_state, numeric=(1,))}
<h2>Failures by reason</h2>
<p class="muted">numbers in the reasons replaced by # so that alike failures count together</p>
{_table(("reason", "trials"), by_reason, numeric=(1,))}
<h2>Safe endings per fault</h2>
<p class="muted">safe: no crash, the plug out of the socket at the end, the physical peak force under the limit</p>
{_table(("fault", "trials", "ended safe", "succeeded"), faults, numeric=(1, 2, 3))}
<h2>Duration percentiles</h2>
{_table(("", "p50", "p90", "p99"), _percentile_rows(summary), numeric=(1, 2, 3))}
<h2>Figures</h2>
{_figures(folder, plots)}
<h2>Failed trials</h2>
{_failed(folder, rows, value_keys, rrd_of)}
</body></html>
"""


def write_report(folder: str | Path, html_text: str) -> Path:
    """Write ``html_text`` as ``folder/report.html`` atomically. Raises OSError."""
    path = Path(folder) / "report.html"
    tmp = path.with_name(f".report.html.{os.getpid()}.tmp")
    try:
        tmp.write_text(html_text, encoding="utf-8")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def publish(results: ResultsDir, summary: dict[str, Any], title: str,
            rrd_of: Callable[[dict[str, Any]], Path | None]) -> Path:
    """Write ``DIR/figures/*.png`` and ``DIR/report.html`` from every row of ``results``
    (``summary``: as for :func:`render`; ``title``: the mission's name). Returns the page's
    path. Raises OSError when a file cannot be written."""
    columns = typed_columns(results.done, results.columns, results.integer_keys)
    limit = next((v for v in columns.get("force_limit_n", []) if v is not None), None)
    plots = write_figures(results.path / "figures", columns, results.value_keys, results.integer_keys, limit)
    plots = [Plot(f"figures/{p.file}", p.title, p.caption) for p in plots]
    page = render(results.path, summary, results.done, plots, results.config, results.value_keys, rrd_of, title)
    return write_report(results.path, page)
