"""A standalone HTML page for the report: the same sections as the markdown, readable in a browser.

Figures and GIFs are embedded as data URIs (each also links to its file beside the page), so the page
shows them wherever it is opened alone: downloaded, mailed, or in MLflow's artifact preview, which
serves one file without its neighbours.
"""

from __future__ import annotations

import base64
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


MIME = {".png": "image/png", ".gif": "image/gif", ".jpg": "image/jpeg", ".svg": "image/svg+xml"}


def _image(src: str, alt: str, base: Path | None) -> str:
    """``<img>`` of the file ``src`` (relative to ``base``), embedded when ``base`` holds it."""
    path = base / src if base is not None else None
    shown = src
    if path is not None and path.is_file():
        mime = MIME.get(path.suffix.lower(), "application/octet-stream")
        shown = f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"
    return f"<a href='{html.escape(src)}'><img src='{shown}' alt='{html.escape(alt)}'></a>"


def to_html(title: str, intro: str, sections: list, base: Path | None = None) -> str:
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
        f"<style>{STYLE}</style></head><body><h1>{html.escape(title)}</h1><p>{inline(intro)}</p>",
    ]
    for name, kind, content in sections:
        parts.append(f"<h2>{html.escape(name)}</h2>")
        if kind == "table":
            parts.append(html_table(*content))
        elif kind == "image":
            parts.append(_image(content, name, base))
        elif kind == "gifs":
            parts.append(
                "<div class='gifs'>"
                + "".join(
                    f"<figure style='display:inline-block'>{_image(g, Path(g).stem, base)}<figcaption>"
                    f"{html.escape(Path(g).stem)}</figcaption></figure>"
                    for g in content
                )
                + "</div>"
            )
        else:
            parts.append(f"<p>{inline(content)}</p>")
    parts.append("</body></html>")
    return "\n".join(parts)
