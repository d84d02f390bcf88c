"""A standalone HTML page for the report: the same sections as the markdown, readable in a browser."""

from __future__ import annotations

import html
import re
from pathlib import Path

from guidepipe.report.tables import html_table

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 4px 8px; text-align: left; }
th { background: #f2f2f2; }
img { max-width: 100%; margin: 0.5em; }
.gifs img { width: 260px; }
"""


def inline(text: str) -> str:
    """Escaped text with the markdown's `code` spans as <code>: the page showed the backticks."""
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(text))


def to_html(title: str, intro: str, sections: list) -> str:
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
        f"<style>{STYLE}</style></head><body><h1>{html.escape(title)}</h1><p>{inline(intro)}</p>",
    ]
    for name, kind, content in sections:
        parts.append(f"<h2>{html.escape(name)}</h2>")
        if kind == "table":
            parts.append(html_table(*content))
        elif kind == "image":
            parts.append(f"<img src='{html.escape(content)}' alt='{html.escape(name)}'>")
        elif kind == "gifs":
            parts.append(
                "<div class='gifs'>"
                + "".join(
                    f"<figure style='display:inline-block'><img src='{html.escape(g)}'><figcaption>"
                    f"{html.escape(Path(g).stem)}</figcaption></figure>"
                    for g in content
                )
                + "</div>"
            )
        else:
            parts.append(f"<p>{inline(content)}</p>")
    parts.append("</body></html>")
    return "\n".join(parts)
