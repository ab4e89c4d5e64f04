"""What the server asks of a browser's page beyond viser's Python API: its query string, the
tab shown in the results panel, and showing a tab.

viser 1.1 gives Python no access to the page's URL (the websocket's address is the page's
without its query string) nor to which tab of a panel is shown (tabs switch in the page
only). It does run JavaScript in the page: plotly.js arrives as a ``RunJavascriptMessage``
(``viser._messages``), which the page runs with ``new Function(source)()``. The scripts here
are sent the same way, to one client, and answer through viser's localStorage messages
(keys the page writes under viser's prefix ``viser-user:`` are what
``client.local_storage.get_item`` reads). This is the only module that uses a private part
of viser (pinned ``viser>=1.1,<1.2``); a client without a connection (a test's stand-in)
runs nothing and reads nothing.

Each script starts with a marker comment, ``/*workbench:<what> <key>*/``: the load bench's
websocket client (:mod:`workbench.apps.bench.probe`), which runs no JavaScript, answers the
query script from it as a page would.
"""

from __future__ import annotations

import json
import re
import secrets
from typing import Any
from urllib.parse import parse_qs

STORAGE_PREFIX = "viser-user:"
"""viser's page keeps the keys of ``client.local_storage`` under this prefix."""
QUERY_KIND = "query"
"""The marker of the query script: ``/*workbench:query <key>*/``."""
SCRIPT_MARK = re.compile(r"^/\*workbench:(\w+) ([\w.\-]+)\*/")
"""A script's marker: what it does and the localStorage key it writes."""


def run_script(client: Any, source: str) -> bool:
    """Run ``source`` (JavaScript) in ``client``'s page; False when there is no page to run
    it in (no websocket connection, or a closed one)."""
    connection = getattr(client, "_websock_connection", None)
    if connection is None:
        return False
    from viser._messages import RunJavascriptMessage

    try:
        connection.queue_message(RunJavascriptMessage(source=source))
    except Exception:  # a closing connection
        return False
    return True


def query_script(key: str) -> str:
    """A script that stores the page's query string (``?presenter=…``) under ``key``."""
    stored = json.dumps(STORAGE_PREFIX + key)
    return f"/*workbench:{QUERY_KIND} {key}*/ localStorage.setItem({stored}, location.search);"


def read_query(client: Any, *, timeout: float = 2.0) -> str:
    """The query string of ``client``'s page (``"?presenter=abc"``; "" when it has none,
    when nothing answers within ``timeout`` s, or for a client without a page).

    The page writes it under a key of this connection's own, read back and removed: two
    tabs of one browser share localStorage, and must not read each other's."""
    key = f"workbench.query.{secrets.token_hex(6)}"
    if not run_script(client, query_script(key)):
        return ""
    try:  # viser sends the script and the read in order; the page answers in order
        value = client.local_storage.get_item(key, timeout=timeout)
        client.local_storage.remove_item(key)
    except Exception:  # no answer in time, or the tab closed
        return ""
    return value if isinstance(value, str) else ""


def query_value(query: str, name: str) -> str | None:
    """The value of ``name`` in a query string (``?presenter=abc&x=1`` → ``abc``), or None."""
    values = parse_qs(query.lstrip("?"), keep_blank_values=True).get(name)
    return values[0] if values else None


def tab_reporter_script(key: str, period_ms: int = 200) -> str:
    """A script that keeps the titles of the tabs the page shows (one per docked tab strip,
    newline-separated) under ``key``, checked every ``period_ms``; a second copy replaces
    the first."""
    storage_key = json.dumps(STORAGE_PREFIX + key)
    return (f"/*workbench:tabs {key}*/ (() => {{"
            " if (window.__workbenchTabs) clearInterval(window.__workbenchTabs);"
            " window.__workbenchTabs = setInterval(() => {"
            "  const shown = Array.from(document.querySelectorAll("
            "'[data-dock-strip] [role=\"tab\"][aria-selected=\"true\"]'))"
            "   .map(e => e.getAttribute('title') || '').filter(t => t).join('\\n');"
            f"  if (localStorage.getItem({storage_key}) !== shown)"
            f"   localStorage.setItem({storage_key}, shown);"
            f" }}, {int(period_ms)}); }})();")


def watch_tabs(client: Any) -> str | None:
    """Start reporting the tabs ``client``'s page shows; the key to read them with
    (:func:`read_tabs`), or None for a client without a page."""
    key = f"workbench.tabs.{secrets.token_hex(6)}"
    return key if run_script(client, tab_reporter_script(key)) else None


def read_tabs(client: Any, key: str, *, timeout: float = 1.0) -> tuple[str, ...] | None:
    """The titles of the tabs the page shows (:func:`watch_tabs`), or None when it did not
    answer (or has not reported yet)."""
    try:
        value = client.local_storage.get_item(key, timeout=timeout)
    except Exception:
        return None
    if not isinstance(value, str):
        return None
    return tuple(t for t in value.split("\n") if t)


def show_tabs_script(titles: tuple[str, ...]) -> str:
    """A script that shows the tabs titled ``titles`` (Enter on a tab of a docked strip
    activates it, as the keyboard does), retrying for a few seconds while the page builds
    its panels."""
    return ("/*workbench:show 0*/ (() => { const want = " + json.dumps(list(titles)) + ";"
            " let tries = 0; const go = () => { let missing = 0;"
            "  for (const title of want) {"
            "   const tab = Array.from(document.querySelectorAll("
            "'[data-dock-strip] [role=\"tab\"]')).find(e => e.getAttribute('title') === title);"
            "   if (!tab) { missing++; continue; }"
            "   if (tab.getAttribute('aria-selected') !== 'true')"
            "    tab.dispatchEvent(new KeyboardEvent('keydown', {key: 'Enter', bubbles: true}));"
            "  }"
            "  if (missing && tries++ < 20) setTimeout(go, 250); }; go(); })();")


def show_tabs(client: Any, titles: tuple[str, ...]) -> bool:
    """Show the tabs titled ``titles`` in ``client``'s page (False: no page)."""
    return bool(titles) and run_script(client, show_tabs_script(titles))
