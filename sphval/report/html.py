"""Self-contained HTML assembly: inline CSS, no scripts, relative links only."""

from __future__ import annotations

import html
import json
import math
from typing import Any, Iterable

__all__ = ["CSS", "Table", "details", "esc", "figure_html", "num", "page", "section"]

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,Helvetica,Arial,sans-serif;
 margin:0 auto;max-width:1200px;padding:1em 1.5em;color:#1a1a1a;line-height:1.45;font-size:15px}
h1{font-size:1.6em;margin-bottom:.2em}h2{font-size:1.3em;border-bottom:1px solid #ccc;
 padding-bottom:.2em;margin-top:1.8em}h3{font-size:1.1em}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:13px}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:right;vertical-align:top}
th{background:#f0f0f0}td.l,th.l{text-align:left}
tr.group td{background:#e8eef6;text-align:left;font-weight:600}
tr.total td{font-weight:600;background:#f7f7f7}
.failed{color:#a40000;font-weight:600}.ok{color:#006400}
.note{color:#555;font-size:.92em}.mono,code,pre{font-family:ui-monospace,Menlo,Consolas,monospace}
pre{background:#f7f7f7;padding:.6em;overflow-x:auto;font-size:12px}
figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:.92em;color:#333}
details{margin:.3em 0}summary{cursor:pointer}
nav ul{list-style:none;padding:0;margin:.3em 0;font-size:.9em;line-height:1.7}
nav li{display:inline}nav li+li:before{content:" · ";color:#888}
.table-wrap{max-width:100%;overflow-x:auto;margin:.6em 0 1.2em}.table-wrap table{margin:0}
.summary{display:flex;flex-wrap:wrap;gap:1em;align-items:flex-start}
.summary-table{flex:1 1 640px;min-width:0}.summary-figure{flex:1 1 440px;max-width:520px}
.summary-figure figure{margin:0}.summary td{white-space:nowrap}.summary th{font-size:12px}
p.verdict{font-size:1.05em;margin:.4em 0}
h1+p{margin-top:.2em}
"""


def esc(v: Any) -> str:
    return html.escape("" if v is None else str(v), quote=True)


def num(v: Any, spec: str = ".3g", reason: str | None = None) -> str:
    """A number cell's content; ``–`` (with the reason as tooltip) for a missing value."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        if reason:
            return f'<span title="{esc(reason)}">–</span>'
        return "–"
    if isinstance(v, bool):
        return esc(v)
    if isinstance(v, int):
        return str(v)
    try:
        return format(float(v), spec)
    except (TypeError, ValueError):
        return esc(v)


class Table:
    """A simple HTML table; cells are pre-escaped HTML strings."""

    def __init__(self, headers: list[str], left: Iterable[int] = (0,), caption: str = ""):
        self.headers = headers
        self.left = set(left)
        self.rows: list[str] = []
        self.caption = caption

    def group(self, text: str) -> None:
        self.rows.append(f'<tr class="group"><td colspan="{len(self.headers)}">{esc(text)}</td></tr>')

    def row(self, cells: list[str], cls: str = "", spans: dict[int, int] | None = None,
            skip: Iterable[int] = ()) -> None:
        spans = spans or {}
        skip = set(skip)
        out = []
        for i, c in enumerate(cells):
            if i in skip:
                continue
            attrs = ' class="l"' if i in self.left else ""
            if spans.get(i, 1) > 1:
                attrs += f' rowspan="{spans[i]}"'
            out.append(f"<td{attrs}>{c}</td>")
        cl = f' class="{cls}"' if cls else ""
        self.rows.append(f"<tr{cl}>" + "".join(out) + "</tr>")

    def html(self) -> str:
        lcls = ' class="l"'
        head = "".join(f"<th{lcls if i in self.left else ''}>{h}</th>"
                       for i, h in enumerate(self.headers))
        cap = f"<caption>{esc(self.caption)}</caption>" if self.caption else ""
        # wide tables scroll inside their own box: the page never overflows sideways
        return ('<div class="table-wrap"><table>' + cap + "<thead><tr>" + head
                + "</tr></thead><tbody>\n" + "\n".join(self.rows) + "\n</tbody></table></div>")


def figure_html(fig) -> str:
    links = f' <a href="{esc(fig.vector)}">[vector]</a>' if fig.vector else ""
    return (f'<figure><img src="{esc(fig.png)}" alt="{esc(fig.caption)}">'
            f"<figcaption>{esc(fig.caption)}{links}</figcaption></figure>")


def details(summary: str, body: str, ident: str | None = None) -> str:
    attr = f' id="{esc(ident)}"' if ident else ""
    return f"<details{attr}><summary>{esc(summary)}</summary>{body}</details>"


def json_block(obj: Any) -> str:
    return "<pre>" + esc(json.dumps(obj, indent=2, sort_keys=True, default=str)) + "</pre>"


def section(anchor: str, title: str, body: str) -> str:
    return f'<section id="{esc(anchor)}"><h2>{esc(title)}</h2>\n{body}\n</section>'


def page(title: str, build_line: str, sections: list[tuple[str, str, str]], intro: str) -> str:
    """The whole document.  ``build_line`` is the only line that varies between builds."""
    nav = "<nav><ul>" + "".join(f'<li><a href="#{esc(a)}">{esc(t)}</a></li>'
                                for a, t, _ in sections) + "</ul></nav>"
    body = "\n".join(section(a, t, b) for a, t, b in sections)
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
        f"<title>{esc(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n"
        f"<h1>{esc(title)}</h1>\n{intro}\n"
        f"{nav}\n"
        f'<p class="note build-time">{esc(build_line)}</p>\n'
        f"{body}\n</body>\n</html>\n"
    )
