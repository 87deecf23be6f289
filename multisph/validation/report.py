"""The validation report: ``report.md`` with its plots as PNG files beside it, ``report.html``
(one self-contained page, the plots inlined) and ``results.json`` (every figure, for the
README's summary table).

Per case: its reference, setup, plots of the simulation against the reference, a table of each
figure against its limit with pass or fail, and the run time; at the top the date, version and
machine and a summary of all cases.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import io
import json
import os
import platform
from pathlib import Path

from multisph import __version__
from multisph.io._atomic import atomic_open
from multisph.validation.case import Case, CaseResult

__all__ = ["machine_description", "summary_rows", "write_report"]


def machine_description() -> str:
    """CPU model, logical cores, memory and Python/OS, in one line."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    memory = ""
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
        memory = f", {pages * size / 2**30:.0f} GiB"
    except (ValueError, OSError, AttributeError):
        pass
    return (f"{cpu}, {os.cpu_count()} logical cores{memory}; Python "
            f"{platform.python_version()}, {platform.system()} {platform.release()}")


def _status(passed: bool | None) -> str:
    return {True: "pass", False: "**FAIL**", None: "reported"}[passed]


def _value(figure) -> str:
    return f"{figure.value:.4g}{(' ' + figure.unit) if figure.unit else ''}"


def summary_rows(entries: list[tuple[Case, CaseResult, float]]) -> list[tuple[str, ...]]:
    """One row per case: name, title, judged figures passed / judged, failed figures with
    their values, run time (s)."""
    rows = []
    for spec, result, seconds in entries:
        judged = [f for f in result.figures if f.judged]
        failed = [f for f in judged if not f.passed]
        rows.append((spec.name, spec.title, f"{len(judged) - len(failed)} / {len(judged)}",
                     "; ".join(f"{f.name} = {_value(f)} ({f.limit_text})" for f in failed)
                     or "none", f"{seconds:.0f}"))
    return rows


def _png(fig) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", metadata={"Software": None})
    return buffer.getvalue()


def write_report(entries: list[tuple[Case, CaseResult, float]], out: str | Path, *,
                 quick: bool, started: _dt.datetime, total_seconds: float) -> dict[str, Path]:
    """Write the report files into ``out``; returns their paths by kind."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stamp = started.strftime("%Y-%m-%d %H:%M")
    machine = machine_description()
    mode = "quick (coarse)" if quick else "full size"
    header = [f"multisph {__version__}, {stamp}, {mode}", f"Machine: {machine}",
              f"Total run time: {total_seconds / 60:.1f} min"]
    rows = summary_rows(entries)

    md = ["# multisph validation report", "", *[f"- {line}" for line in header], "",
          "| case | what | figures passed | failed (value, limit) | run time (s) |",
          "|---|---|---|---|---|"]
    md += [f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]} |" for r in rows]
    doc = ["<!doctype html><html><head><meta charset='utf-8'><title>multisph validation</title>",
           "<style>body{font-family:sans-serif;margin:2em auto;max-width:1100px;color:#222}"
           "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;"
           "padding:0.2em 0.6em;text-align:left}.fail{color:#b00;font-weight:bold}"
           ".pass{color:#070}img{max-width:640px}</style></head><body>",
           "<h1>multisph validation report</h1>",
           "<ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in header) + "</ul>",
           "<table><tr><th>case</th><th>what</th><th>figures passed</th>"
           "<th>failed (value, limit)</th><th>run time (s)</th></tr>"]
    doc += ["<tr>" + "".join(f"<td>{html.escape(c.replace('**', ''))}</td>" for c in r) + "</tr>"
            for r in rows]
    doc.append("</table>")
    results = {"version": __version__, "date": stamp, "machine": machine, "quick": quick,
               "total_seconds": total_seconds, "cases": {}}
    for spec, result, seconds in entries:
        md += ["", f"## {spec.name}: {spec.title}", "", f"Reference: {spec.reference}.", "",
               f"Setup: {result.setup}.", "", f"Run time: {seconds:.0f} s.", ""]
        doc += [f"<h2>{html.escape(spec.name)}: {html.escape(spec.title)}</h2>",
                f"<p>Reference: {html.escape(spec.reference)}.</p>",
                f"<p>Setup: {html.escape(result.setup)}.</p>",
                f"<p>Run time: {seconds:.0f} s.</p>"]
        for k, (title, fig) in enumerate(result.plots):
            data = _png(fig)
            name = f"{spec.name}_{k}.png"
            with atomic_open(out / name) as fh:
                fh.write(data)
            md += [f"![{title}]({name})", ""]
            doc.append(f"<figure><img alt='{html.escape(title)}' src='data:image/png;base64,"
                       f"{base64.b64encode(data).decode('ascii')}'><figcaption>"
                       f"{html.escape(title)}</figcaption></figure>")
        md += ["| figure | value | limit | result | note |", "|---|---|---|---|---|"]
        doc.append("<table><tr><th>figure</th><th>value</th><th>limit</th><th>result</th>"
                   "<th>note</th></tr>")
        for f in result.figures:
            md.append(f"| {f.name} | {_value(f)} | {f.limit_text} | {_status(f.passed)} | "
                      f"{f.note} |")
            css = {True: "pass", False: "fail", None: ""}[f.passed]
            doc.append(f"<tr><td>{html.escape(f.name)}</td><td>{html.escape(_value(f))}</td>"
                       f"<td>{html.escape(f.limit_text)}</td><td class='{css}'>"
                       f"{_status(f.passed).replace('**', '')}</td><td>{html.escape(f.note)}"
                       "</td></tr>")
        doc.append("</table>")
        results["cases"][spec.name] = {
            "title": spec.title, "seconds": seconds, "setup": result.setup,
            "figures": [{"name": f.name, "value": f.value, "limit": f.limit, "op": f.op,
                         "unit": f.unit, "passed": f.passed, "note": f.note}
                        for f in result.figures]}
    doc.append("</body></html>")
    paths = {"markdown": out / "report.md", "html": out / "report.html",
             "json": out / "results.json"}
    with atomic_open(paths["markdown"]) as fh:
        fh.write(("\n".join(md) + "\n").encode("utf-8"))
    with atomic_open(paths["html"]) as fh:
        fh.write("\n".join(doc).encode("utf-8"))
    with atomic_open(paths["json"]) as fh:
        fh.write((json.dumps(results, indent=1, allow_nan=True) + "\n").encode("utf-8"))
    return paths
