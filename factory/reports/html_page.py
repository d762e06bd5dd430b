"""The layout of a report's HTML page: the page, its tables, notes and figures.

The page needs nothing but itself: no external URL, no script, a small inline style
sheet, plots as inline SVG (:func:`svg_of`: text kept as text, ids salted with the
figure id, no date, so the same figure gives the same bytes). Every table has the
units in its headers (shares in percent).

>>> escape_text("<a & b>")
'&lt;a &amp; b&gt;'
>>> time_scale(4 * 3600.0), time_scale(600.0), time_scale(30.0)
((3600.0, 'h'), (60.0, 'min'), (1.0, 's'))
"""

from __future__ import annotations

import html
import io
import re
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from .display import display_frame
from .tables import label

__all__ = [
    "escape_text",
    "figure_html",
    "meta_html",
    "new_figure",
    "notes_html",
    "page_html",
    "safe_plot",
    "svg_of",
    "table_html",
    "time_scale",
]

_CSS = """
:root { --fg: #1d232b; --muted: #5c6670; --line: #d5dbe1; --head: #eef2f6; --accent: #1f5f99; }
* { box-sizing: border-box; }
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif;
       color: var(--fg); margin: 0; background: #fafbfc; }
header { background: #1f3b57; color: #fff; padding: 18px 32px 14px; }
header h1 { margin: 0 0 4px; font-size: 24px; }
header p { margin: 0; color: #d6e2ee; font-size: 13px; }
nav { padding: 8px 32px; background: #e8eef4; border-bottom: 1px solid var(--line); font-size: 13px; }
nav a { color: var(--accent); margin-right: 14px; text-decoration: none; }
main { padding: 8px 32px 32px; max-width: 1280px; }
section { margin: 18px 0 28px; }
h2 { font-size: 19px; border-bottom: 2px solid var(--line); padding-bottom: 4px; margin: 24px 0 12px; }
figure.plot { margin: 12px 0 20px; padding: 10px; background: #fff; border: 1px solid var(--line);
              border-radius: 6px; }
figure.plot svg { display: block; width: 100%; max-width: 960px; height: auto; }
figcaption { color: var(--muted); font-size: 13px; margin-top: 6px; }
table { border-collapse: collapse; margin: 8px 0 16px; font-size: 13px; background: #fff; }
th, td { border: 1px solid var(--line); padding: 3px 8px; }
th { background: var(--head); text-align: left; font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
.scroll { overflow-x: auto; max-width: 100%; }
p.note { color: #7a4b00; background: #fff6e0; border-left: 4px solid #f0b429; padding: 6px 10px; }
dl.meta { display: grid; grid-template-columns: max-content 1fr; gap: 2px 14px; font-size: 13px; }
dl.meta dt { color: var(--muted); }
dl.meta dd { margin: 0; font-family: ui-monospace, monospace; word-break: break-all; }
footer { color: var(--muted); font-size: 12px; padding: 0 32px 24px; }
"""


def escape_text(text: Any) -> str:
    """HTML-escape any value's text."""
    return html.escape(str(text), quote=True)


def svg_of(fig: Figure, salt: str) -> str:
    """The figure as an inline ``<svg>`` element (no XML prologue); the figure is cleared after.

    Text stays text (``svg.fonttype = none``); ``salt`` (the figure id) makes the ids the
    SVG refers to (clip paths, glyphs) unique on the page and the output deterministic.
    """
    buf = io.StringIO()
    try:
        with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": salt}):
            fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
    finally:
        fig.clear()
    text = buf.getvalue()
    start = text.find("<svg")
    svg = text[start:] if start >= 0 else text
    svg = re.sub(r"\s*<metadata>.*?</metadata>", "", svg, count=1, flags=re.DOTALL)  # RDF block, no use inline
    return svg.replace("<svg ", f'<svg role="img" aria-label="{escape_text(salt)}" ', 1)


def figure_html(fig_id: str, fig: Figure, caption: str) -> str:
    """``<figure class="plot" id=fig_id>`` with the figure as inline SVG and its caption (HTML)."""
    return (
        f'<figure class="plot" id="{escape_text(fig_id)}">\n{svg_of(fig, fig_id)}\n'
        f"<figcaption>{caption}</figcaption>\n</figure>\n"
    )


def new_figure(width_in: float, height_in: float) -> Figure:
    """A matplotlib ``Figure`` of ``width_in`` x ``height_in`` inches at 96 dpi (no pyplot)."""
    fig = Figure(figsize=(width_in, height_in), dpi=96, layout="constrained")
    return fig


def _cell(value: Any, shown: str) -> str:
    """A table cell: numbers as ``shown`` (rounded for display, :mod:`factory.reports.display`)."""
    if isinstance(value, bool | np.bool_):
        return f"<td>{'yes' if value else 'no'}</td>"
    if isinstance(value, int | np.integer | float | np.floating):
        return f'<td class="num">{escape_text(shown)}</td>'
    if value is None or value is pd.NA:
        return "<td>–</td>"
    return f"<td>{escape_text(value)}</td>"


def table_html(df: pd.DataFrame, table_id: str, max_rows: int = 200) -> str:
    """A table with units in the headers (shares in percent); at most ``max_rows`` rows."""
    if df.empty:
        return '<p class="note">(no rows)</p>\n'
    cols = [str(c) for c in df.columns]
    head = "".join(f"<th>{escape_text(label(c))}</th>" for c in cols)
    rows = df.head(max_rows)
    shown = display_frame(rows, missing="–")
    body = []
    for row, texts in zip(rows.itertuples(index=False), shown.itertuples(index=False), strict=True):
        body.append("<tr>" + "".join(_cell(v, s) for v, s in zip(row, texts, strict=True)) + "</tr>")
    more = ""
    if len(df) > max_rows:
        more = f'<p class="note">{len(df) - max_rows} more rows not shown (all of them with --csv).</p>\n'
    return (
        f'<div class="scroll"><table id="{escape_text(table_id)}"><thead><tr>{head}</tr></thead>\n'
        f"<tbody>\n" + "\n".join(body) + "\n</tbody></table></div>\n" + more
    )


def page_html(title: str, subtitle: str, sections: Sequence[tuple[str, str, str]], footer: str) -> str:
    """The whole document: header, a link bar to the sections ``(id, heading, HTML)``, footer."""
    nav = "".join(f'<a href="#{sid}">{escape_text(head)}</a>' for sid, head, _ in sections)
    body = "".join(
        f'<section id="{sid}">\n<h2>{escape_text(head)}</h2>\n{content}</section>\n' for sid, head, content in sections
    )
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        '<link rel="icon" href="data:,">\n'
        f"<title>{escape_text(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        f"<header><h1>{escape_text(title)}</h1><p>{escape_text(subtitle)}</p></header>\n"
        f"<nav>{nav}</nav>\n<main>\n{body}</main>\n<footer>{escape_text(footer)}</footer>\n</body>\n</html>\n"
    )


def notes_html(notes: Iterable[str]) -> str:
    """Each note as a highlighted paragraph."""
    return "".join(f'<p class="note">{escape_text(n)}</p>\n' for n in notes)


def time_scale(span_s: float) -> tuple[float, str]:
    """Divisor and unit label for a time axis spanning ``span_s`` seconds."""
    if span_s >= 3 * 3600:
        return 3600.0, "h"
    if span_s >= 3 * 60:
        return 60.0, "min"
    return 1.0, "s"


def meta_html(items: Iterable[tuple[str, Any]]) -> str:
    """A definition list of ``(name, value)`` pairs; empty values are left out."""
    rows = "".join(f"<dt>{escape_text(k)}</dt><dd>{escape_text(v)}</dd>" for k, v in items if v not in (None, ""))
    return f'<dl class="meta">{rows}</dl>\n'


def safe_plot(plot: Callable[[], str], what: str, notes: list[str]) -> str:
    """A plot, or a note saying why it is missing (a plot never breaks the page)."""
    try:
        return plot()
    except (ValueError, KeyError, IndexError, TypeError) as exc:
        notes.append(f"no {what} plot: {type(exc).__name__}: {' '.join(str(exc).split())}")
        return ""
