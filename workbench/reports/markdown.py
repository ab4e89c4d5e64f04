"""A small, safe Markdown → HTML converter for the texts the workbench ships (lessons).

The subset, and nothing more: paragraphs (blocks separated by a blank line; the lines of a
block join), ``*emphasis*`` / ``_emphasis_``, ``**strong**``, ```code```, lists (lines
starting ``- ``, ``* `` or ``1. ``; an indented line continues the item) and links
``[text](url)`` to ``http(s)://``, ``mailto:``, ``#anchors`` or relative paths. Everything
else is text: every ``<``, ``>``, ``&`` and quote is escaped, so raw HTML in a text shows as
written and never runs; a link to any other scheme (``javascript:`` …) stays plain text.
"""

from __future__ import annotations

import html
import re

_ITEM = re.compile(r"^(?:[-*]|\d{1,3}[.)])\s+")
_ORDERED = re.compile(r"^\d{1,3}[.)]\s+")
_CODE = re.compile(r"`([^`\n]+)`")
_LINK = re.compile(r"\[([^\]\n]+)\]\(([^()\s]+)\)")
_STRONG = re.compile(r"\*\*(?=\S)(.+?)(?<=\S)\*\*")
_EMPHASIS = re.compile(r"(?<![\w*])\*(?=\S)(.+?)(?<=\S)\*(?![\w*])"
                       r"|(?<![\w_])_(?=\S)(.+?)(?<=\S)_(?![\w_])")
_SAFE_URL = re.compile(r"^(?:https?://|mailto:|#|(?![\w+.-]*:))", re.IGNORECASE)


def to_html(text: str) -> str:
    """``text`` (the subset above) as an HTML fragment: ``<p>``, ``<ul>``/``<ol>`` blocks."""
    blocks, current = [], []
    for line in text.replace("\r\n", "\n").split("\n"):
        if line.strip():
            current.append(line.rstrip())
        elif current:
            blocks.append(current)
            current = []
    if current:
        blocks.append(current)
    return "\n".join(_block(lines) for lines in blocks)


def _block(lines: list[str]) -> str:
    first = lines[0].lstrip()
    if not _ITEM.match(first):
        return f"<p>{inline(' '.join(line.strip() for line in lines))}</p>"
    items: list[str] = []
    for line in lines:
        stripped = line.lstrip()
        if _ITEM.match(stripped) and len(line) - len(stripped) < 2:
            items.append(_ITEM.sub("", stripped, count=1))
        else:  # an indented (or unmarked) line continues the item
            items[-1] += " " + stripped
    tag = "ol" if _ORDERED.match(first) else "ul"
    return f"<{tag}>" + "".join(f"<li>{inline(item)}</li>" for item in items) + f"</{tag}>"


def inline(text: str) -> str:
    """One line of text with code, links, strong and emphasis; everything else escaped."""
    out, last = [], 0
    for m in _CODE.finditer(text):
        out.append(_spans(text[last:m.start()]))
        out.append(f"<code>{html.escape(m.group(1))}</code>")
        last = m.end()
    out.append(_spans(text[last:]))
    return "".join(out)


def _spans(text: str) -> str:
    """Links, strong and emphasis of text without code spans, escaped first."""
    out, last = [], 0
    for m in _LINK.finditer(text):
        out.append(_emphasis(html.escape(text[last:m.start()])))
        label, url = m.group(1), m.group(2)
        if _SAFE_URL.match(url):
            out.append(f'<a href="{html.escape(url)}">{_emphasis(html.escape(label))}</a>')
        else:
            out.append(_emphasis(html.escape(m.group(0))))
        last = m.end()
    out.append(_emphasis(html.escape(text[last:])))
    return "".join(out)


def _emphasis(escaped: str) -> str:
    escaped = _STRONG.sub(r"<strong>\1</strong>", escaped)
    return _EMPHASIS.sub(lambda m: f"<em>{m.group(1) or m.group(2)}</em>", escaped)
