"""HTML pieces shared by the batch report and the mission page: style, embedded images, tables."""

from __future__ import annotations

import base64
import html

CSS = """
body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:90%}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:left}
th{background:#f0f0f0} img{max-width:100%} .fig{margin:1em 0}
details{margin:0.5em 0} code{background:#f5f5f5;padding:0 3px}
"""


def data_uri(data: bytes, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def figure(png: bytes, alt: str) -> str:
    return f'<div class="fig"><img alt="{html.escape(alt)}" src="{data_uri(png, "image/png")}"></div>'


def table(head: list[str], body: list[list[str]]) -> str:
    h = "".join(f"<th>{html.escape(x)}</th>" for x in head)
    rows = "".join("<tr>" + "".join(f"<td>{html.escape(x)}</td>" for x in row) + "</tr>" for row in body)
    thead = f"<thead><tr>{h}</tr></thead>" if head else ""  # no head: a key-value table
    return f"<table>{thead}<tbody>{rows}</tbody></table>"


def document(title: str, parts: list[str], css: str = "") -> str:
    """A whole page: nothing loaded from outside it."""
    return ("<!DOCTYPE html><html><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{CSS}{css}</style></head><body>"
            + "\n".join(parts) + "</body></html>\n")
