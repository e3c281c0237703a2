"""A suite's table, three ways: ``suite.csv`` (a row per run), ``suite.md`` (Markdown, for notes)
and the fixed-width text ``omnisurf suite`` prints; each file written whole.

A row (``tuning.scenario_suite.judge``) holds ``run``, ``scenario``, ``seed``, a figure per
metric column (None where the run has none), ``wall_s``, ``result`` (PASS or FAIL), ``failed``
(the missed targets, or ``error``) and ``error``.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

from analysis.files import write_text_whole
from tuning.suite_targets import Target

CSV_FILE = "suite.csv"
MARKDOWN_FILE = "suite.md"


def write_tables(
    out: Path,
    rows: list[dict[str, Any]],
    columns: list[str],
    targets: dict[str, Target],
    total: int,
) -> None:
    """``out/suite.csv`` and ``out/suite.md`` of ``rows`` (of ``total`` runs)."""
    write_text_whole(out / CSV_FILE, csv_text(rows, columns))
    write_text_whole(out / MARKDOWN_FILE, markdown(rows, columns, targets, total))


def csv_text(rows: list[dict[str, Any]], columns: list[str]) -> str:
    names = ["run", "scenario", "seed", *columns, "wall_s", "result", "failed", "error"]
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=names, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        cells = {k: "" if row.get(k) is None else row.get(k) for k in names}
        cells["failed"] = " ".join(row["failed"])
        writer.writerow(cells)
    return text.getvalue()


def format_table(rows: list[dict[str, Any]], columns: list[str]) -> str:
    """The rows as a fixed-width table: scenario, seed, the figures, PASS/FAIL and the missed
    targets (a run that could not run: its error)."""
    widths = [max([8, *(len(r["scenario"]) for r in rows)]), 4, *(max(len(c), 8) for c in columns)]
    head = ["scenario".ljust(widths[0]), "seed".rjust(4)]
    head += [c.rjust(w) for c, w in zip(columns, widths[2:], strict=True)]
    lines = ["  ".join([*head, "result", "failed"])]
    for row in rows:
        cells = [row["scenario"].ljust(widths[0]), str(row["seed"]).rjust(4)]
        cells += [_cell(row.get(c)).rjust(w) for c, w in zip(columns, widths[2:], strict=True)]
        cells += [row["result"].ljust(6), _why(row)]
        lines.append("  ".join(cells).rstrip())
    return "\n".join(lines)


def markdown(
    rows: list[dict[str, Any]], columns: list[str], targets: dict[str, Target], total: int
) -> str:
    """The table in Markdown, then the targets and the summary line."""
    names = ["scenario", "seed", *columns, "result", "failed"]
    lines = [
        "| " + " | ".join(names) + " |",
        "|" + "|".join(["---", "---:", *("---:" for _ in columns), "---", "---"]) + "|",
    ]
    for row in rows:
        cells = [row["scenario"], str(row["seed"]), *(_cell(row.get(c)) for c in columns)]
        cells += [row["result"], _why(row)]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    lines += ["", f"Targets: {', '.join(t.text() for t in targets.values())}", ""]
    lines.append(summary(rows, total))
    return "\n".join(lines) + "\n"


def summary(rows: list[dict[str, Any]], total: int) -> str:
    """``11 runs: 9 PASS, 2 FAIL (bowl-s1, steps_panel-s1)``; ``3 of 11 runs: ...`` when some
    did not finish."""
    failed = [r["run"] for r in rows if r["result"] != "PASS"]
    runs = f"{total} runs" if len(rows) == total else f"{len(rows)} of {total} runs"
    text = f"{runs}: {len(rows) - len(failed)} PASS, {len(failed)} FAIL"
    return text + (f" ({', '.join(failed)})" if failed else "")


def progress_line(row: dict[str, Any], done: int, total: int) -> str:
    """``[3/11] bowl-s1  41.2 s  FAIL force_rmse_n>1.3``: a finished run."""
    wall = row.get("wall_s")
    took = f"{wall:.1f} s" if isinstance(wall, int | float) else "– s"
    width = len(str(total))
    return f"[{done:>{width}}/{total}] {row['run']}  {took}  {row['result']}  {_why(row)}".rstrip()


def _why(row: dict[str, Any]) -> str:
    if row["error"]:
        return f"error: {row['error']}"
    return " ".join(row["failed"])


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.3f}"
    return "–" if value is None else str(value)
