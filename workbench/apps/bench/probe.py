"""A minimal viser client for load tests and benches: one websocket, no browser.

It speaks just enough of viser 1.1's protocol to stand in for a browser tab:

* **Wire format.** The websocket subprotocol is ``viser-v<server version>`` (viser rejects a
  mismatch). Client → server: one msgpack map per binary frame, its ``"type"`` the message
  class name. Server → client: ``[u64 LE msgpack size][u64 LE compressed size]`` then
  ``zstd(msgpack {"messages": [...], "timestampSec", "binaryBufferLengths"})`` and raw
  binary buffers (numpy arrays, which only scene messages carry; they are not decoded).
* **Sent.** ``ViewerCameraMessage`` once after connecting: viser counts a client as
  connected, and runs the app's ``on_client_connect``, only after its first camera
  message. ``GuiUpdateMessage {uuid, updates: {"value": v}}``: exactly what the browser
  sends when a slider, number box, dropdown or checkbox changes (the server casts the value
  to the element's type and runs its ``on_update`` callbacks). ``LocalStorageGetItemResponse
  Message``: the answer to the server's localStorage reads, from this probe's own dict.
* **Received.** ``Gui*Message`` creations (``uuid``, ``container_uuid``, ``props`` with
  ``label``, ``value`` for inputs), ``GuiUpdateMessage`` (property changes: ``value``,
  ``_markdown``, ``_plotly_json_str``, ``visible``, …), ``GuiRemoveMessage``,
  ``LocalStorageSetItemMessage`` / ``LocalStorageGetItemRequestMessage``. Everything else
  (scene, notifications, theme) is counted and dropped.
* **Scripts.** The probe runs no JavaScript; of the workbench's own page scripts
  (:mod:`workbench.apps.gui.page`) it answers the one that stores the page's query string,
  from its ``query`` (``"?presenter=TOKEN"`` makes it the presenter's browser), as a page
  would. Others (plotly.js) are dropped.

A reader thread decodes every frame as it arrives (a client that stops reading makes the
server buffer for it). Element state is guarded by one condition variable;
:meth:`Probe.wait_until` blocks on it.
"""

from __future__ import annotations

import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import msgspec.msgpack
import websockets.exceptions
import websockets.sync.client
import zstandard

from ..gui.page import QUERY_KIND, SCRIPT_MARK

OnUpdate = Callable[["Element", dict[str, Any], float], None]
"""Called in the reader thread with (element, changed properties, receive time)."""


@dataclass
class Element:
    """One GUI element as this client knows it."""

    uuid: str
    type: str
    """viser's message type, e.g. ``GuiSliderMessage``, ``GuiMarkdownMessage``."""
    container: str
    props: dict[str, Any]
    value: Any = None
    updated_at: float = field(default_factory=time.perf_counter)
    """``time.perf_counter()`` when the last creation or update of it was received."""

    @property
    def label(self) -> str:
        return str(self.props.get("label") or "")

    @property
    def markdown(self) -> str:
        """A markdown element's content ("" for other elements)."""
        return str(self.props.get("_markdown") or "")


class Probe:
    """One websocket session with a viser server, seen as a browser would see it.

    Parameters
    ----------
    url : str
        ``ws://127.0.0.1:<port>``.
    storage : dict, optional
        This "browser's" localStorage (shared between probes to model a reconnect of the
        same browser; a fresh dict by default).
    on_update : callable(element, updates, t), optional
        Called in the reader thread for every creation or update of an element.
    query : str
        The query string of this "browser's" page (``"?presenter=TOKEN"``; "" for none).
    """

    def __init__(self, url: str, *, storage: dict[str, str] | None = None,
                 on_update: OnUpdate | None = None, open_timeout: float = 10.0,
                 query: str = "") -> None:
        import viser

        self.url = url
        self.query = query
        self.storage: dict[str, str] = {} if storage is None else storage
        self.on_update = on_update
        self.elements: dict[str, Element] = {}
        self.frames = 0
        self.messages = 0
        self.bytes_received = 0
        self.closed = threading.Event()
        self.error: BaseException | None = None
        self._cond = threading.Condition()
        self._send_lock = threading.Lock()
        self._zstd = zstandard.ZstdDecompressor()
        self._ws = websockets.sync.client.connect(
            url, subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
            max_size=None, compression=None, open_timeout=open_timeout)
        self._reader = threading.Thread(target=self._read_loop, name="probe-reader",
                                        daemon=True)
        self._reader.start()
        self._send({"type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0),
                    "position": (0.0, 0.0, 5.0), "fov": 1.0, "near": 0.01, "far": 1000.0,
                    "image_height": 720, "image_width": 1280, "look_at": (0.0, 0.0, 0.0),
                    "up_direction": (0.0, 0.0, 1.0)})

    # -- life cycle ----------------------------------------------------------------------
    def close(self) -> None:
        """Close the websocket (the server sees a dropped tab) and stop reading."""
        try:
            self._ws.close()
        finally:
            self._reader.join(timeout=5.0)
            self.closed.set()

    def __enter__(self) -> "Probe":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # -- finding and changing controls ----------------------------------------------------
    def find(self, label: str, *, type: str | None = None) -> Element | None:
        """The newest live element with this label (and message type), or None."""
        with self._cond:
            hits = [e for e in self.elements.values()
                    if e.label == label and (type is None or e.type == type)]
        return hits[-1] if hits else None

    def wait_for(self, label: str, *, type: str | None = None, timeout: float = 30.0
                 ) -> Element:
        """Wait until an element with this label exists (the GUI is built)."""
        found: list[Element] = []

        def there() -> bool:
            e = self.find(label, type=type)
            if e is not None:
                found.append(e)
            return e is not None
        if not self.wait_until(there, timeout=timeout):
            raise TimeoutError(f"no GUI element labelled {label!r} after {timeout:g} s")
        return found[-1]

    def set_value(self, element: Element | str, value: Any) -> float:
        """Send the browser's change message for a control; returns the send time
        (``time.perf_counter()``)."""
        e = self.wait_for(element) if isinstance(element, str) else element
        with self._cond:
            e.value = value  # the browser shows its own change at once
        t = time.perf_counter()
        self._send({"type": "GuiUpdateMessage", "uuid": e.uuid, "updates": {"value": value}})
        return t

    def markdowns(self) -> list[Element]:
        with self._cond:
            return [e for e in self.elements.values() if e.type == "GuiMarkdownMessage"]

    def wait_until(self, predicate: Callable[[], bool], *, timeout: float = 30.0) -> bool:
        """Re-check ``predicate`` after every received frame; False on timeout or when
        the connection closed first."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                if predicate():
                    return True
                left = deadline - time.monotonic()
                if left <= 0 or self.closed.is_set():
                    return False
                self._cond.wait(min(left, 0.5))

    # -- the wire ------------------------------------------------------------------------
    def _send(self, message: dict[str, Any]) -> None:
        data = msgspec.msgpack.encode(message)
        with self._send_lock:
            self._ws.send(data)

    def _read_loop(self) -> None:
        try:
            for frame in self._ws:
                if isinstance(frame, str):
                    continue
                t = time.perf_counter()
                size, csize = struct.unpack_from("<QQ", frame, 0)
                inner = self._zstd.decompress(frame[16:16 + csize], max_output_size=size)
                batch = msgspec.msgpack.decode(inner)
                self.bytes_received += len(frame)
                replies: list[dict[str, Any]] = []
                with self._cond:
                    self.frames += 1
                    for m in batch.get("messages", ()):
                        self.messages += 1
                        self._handle(m, t, replies)
                    self._cond.notify_all()
                for reply in replies:
                    self._send(reply)
        except websockets.exceptions.ConnectionClosed:
            pass
        except BaseException as exc:  # noqa: BLE001 - reported through .error
            self.error = exc
        finally:
            self.closed.set()
            with self._cond:
                self._cond.notify_all()

    def _handle(self, m: dict[str, Any], t: float, replies: list[dict[str, Any]]) -> None:
        kind = m.get("type", "")
        if kind == "GuiUpdateMessage":
            e = self.elements.get(m["uuid"])
            if e is not None:
                updates = dict(m["updates"])
                if "value" in updates:
                    e.value = updates["value"]
                e.props.update({k: v for k, v in updates.items() if k != "value"})
                e.updated_at = t
                self._notify(e, updates, t)
        elif kind == "GuiRemoveMessage":
            self.elements.pop(m["uuid"], None)
        elif kind.startswith("Gui") and "uuid" in m and isinstance(m.get("props"), dict):
            e = Element(m["uuid"], kind, str(m.get("container_uuid", "")), dict(m["props"]),
                        m.get("value"), t)
            self.elements.pop(e.uuid, None)  # re-created: newest last
            self.elements[e.uuid] = e
            self._notify(e, {"value": e.value, **e.props}, t)
        elif kind == "LocalStorageSetItemMessage":
            self.storage[m["key"]] = m["value"]
        elif kind == "LocalStorageRemoveItemMessage":
            self.storage.pop(m["key"], None)
        elif kind == "RunJavascriptMessage":
            mark = SCRIPT_MARK.match(str(m.get("source", ""))[:200])
            if mark is not None and mark.group(1) == QUERY_KIND:
                self.storage[mark.group(2)] = self.query  # what the page's script stores
        elif kind == "LocalStorageGetItemRequestMessage":
            replies.append({"type": "LocalStorageGetItemResponseMessage",
                            "value": self.storage.get(m["key"]), "error": None,
                            "request_uuid": m["request_uuid"]})

    def _notify(self, e: Element, updates: dict[str, Any], t: float) -> None:
        if self.on_update is not None:
            try:
                self.on_update(e, updates, t)
            except Exception:  # a bench's hook must not kill the reader
                import traceback

                traceback.print_exc()
