"""What the controls of every feature share (:class:`FeaturePanel`): their session's
commands, callbacks that ignore the panels' own writes, and writes that send only what
changed.

Setting a control from Python fires its callbacks at once, in the same thread (viser).
While the panels put controls at the settings' values (:meth:`FeaturePanel.quietly`) the
callbacks that fire in that thread are dropped; a browser's change, in viser's thread
pool, is not.
"""

from __future__ import annotations

import threading
from typing import Any, Callable

import viser

import models

from ..protocol import Commands, Mutation
from ..settings import Settings
from ..settings.fields import FieldRange
from ..settings.vehicle import CONTROLLER_LABELS

TITLES = {name: models.SPECS[name].title for name in models.NAMES}
MODEL_BY_TITLE = {title: name for name, title in TITLES.items()}
LABEL_BY_CONTROLLER = {v: k for k, v in CONTROLLER_LABELS.items()}

CONTROL_TYPES = (viser.GuiInputHandle, viser.GuiButtonHandle, viser.GuiUploadButtonHandle,
                 viser.GuiButtonGroupHandle)
"""The viser handles a user changes something with (what read-only disables; viser cannot
disable a button group, so read-only hides those)."""

Status = Callable[..., None]
"""``status(text, level="info")``: the status line at the top of the controls."""


class Quiet(threading.local):
    """``with quiet:`` sets control values without their callbacks acting (in this thread
    only)."""

    depth = 0
    """> 0 while the panels set control values in this thread."""

    def __enter__(self) -> None:
        self.depth += 1

    def __exit__(self, *exc: Any) -> None:
        self.depth -= 1


class FeaturePanel:
    """The controls of one feature, and the glue from them to the session's commands.

    A feature builds its widgets once — :meth:`build` its folders of the left panel,
    :meth:`build_tab` its tab of the results panel (:attr:`tab`) — and :meth:`wire` connects
    their callbacks; each callback hands a :class:`~..settings.Settings` method (or another
    :class:`~..protocol.Commands` call) to the session. :meth:`rebuild` re-creates the controls
    that depend on the vehicle, :meth:`sync` puts every control at the settings' values
    (callbacks quiet), :meth:`refresh` the notes that follow every change. Each does nothing
    unless the feature has something of that kind.

    Parameters
    ----------
    gui, commands
        As :class:`~workbench.apps.gui.panels.Panels` takes them.
    quiet
        The panels' one :class:`Quiet` (shared: any feature's writes are quiet for all).
    status
        The status line (:data:`Status`).
    """

    tab: str | None = None
    """The results panel's tab this feature fills (:meth:`build_tab`), if any."""

    def __init__(self, gui: Any, commands: Commands, quiet: Quiet, status: Status) -> None:
        self.gui, self.cmd = gui, commands
        self._quiet = quiet
        self._status = status
        self._built_for = ""
        """The model the vehicle's controls were built for (late events of the previous
        vehicle's sliders are dropped)."""
        self._vehicle_handles: list[Any] = []

    def build(self, settings: Settings) -> None:
        """Create this feature's folders of the left panel."""

    def build_tab(self, settings: Settings) -> None:
        """Fill this feature's tab of the results panel (:attr:`tab`)."""

    def wire(self) -> None:
        """Connect the callbacks of the controls :meth:`build` / :meth:`build_tab` made."""

    def rebuild(self, settings: Settings) -> None:
        """Re-create (and wire) the controls that depend on the vehicle."""

    def sync(self, settings: Settings) -> None:
        """Put the controls at the values ``settings`` hold (called quietly)."""

    def refresh(self, settings: Settings) -> None:
        """The notes that follow every change of settings."""

    def controls(self) -> list[Any]:
        """Every control of this feature — the inputs, buttons and uploads its attributes
        hold, directly or in a dict, list or tuple — once each: what read-only disables
        (a feature added later is covered without a line of its own)."""
        out: dict[int, Any] = {}
        for value in vars(self).values():
            items = (value.values() if isinstance(value, dict)
                     else value if isinstance(value, (list, tuple)) else (value,))
            out.update((id(h), h) for h in items if isinstance(h, CONTROL_TYPES))
        return list(out.values())

    # -- for the features -----------------------------------------------------------------
    def quietly(self) -> Quiet:
        """``with self.quietly():`` set control values without their callbacks acting (in
        this thread only)."""
        return self._quiet

    def set_status(self, text: str, *, level: str = "info") -> None:
        self._status(text, level=level)

    def _on(self, handle: Any, callback: Callable[[Any], Any]) -> None:
        """``callback(event)`` on each change of ``handle`` by the user, with
        ``event.target.value`` the value as it arrived."""
        def cb(event: Any) -> None:
            if self._quiet.depth:
                return
            arrived = Arrived(event)
            callback(arrived)
            # A change under way as this value arrived (its sync waits for no callback)
            # may have put the control back before this one took the session's lock.
            if handle.value != arrived.target.value:
                self.cmd.resync()
        handle.on_update(cb)

    def _change(self, mutate: Mutation, **kw: Any) -> Callable[[Any], None]:
        """A callback that hands ``mutate`` to the session (see :meth:`Commands.change`)."""
        return lambda event: self.cmd.change(mutate, **kw)

    def _drop_vehicle_controls(self, settings: Settings) -> None:
        """Remove the previous vehicle's controls; those made next are ``settings``'."""
        for h in self._vehicle_handles:
            h.remove()
        self._vehicle_handles.clear()
        self._built_for = settings.model


class Arrived:
    """A viser event whose ``target.value`` is the control's value when the event reached
    the callback (the handle's own value may be re-set meanwhile by another thread)."""

    def __init__(self, event: Any) -> None:
        self.client = getattr(event, "client", None)
        self.client_id = getattr(event, "client_id", None)
        self.target = _ValueAsArrived(event.target)


class _ValueAsArrived:
    def __init__(self, handle: Any) -> None:
        self._handle = handle
        self.value = handle.value

    def __getattr__(self, name: str) -> Any:
        return getattr(self._handle, name)


def put(handle: Any, value: Any) -> None:
    """Assign only a changed value (each assignment is a message to the browser)."""
    if handle.value != value:
        handle.value = value


def clip(value: float, rng: FieldRange) -> float:
    return min(max(float(value), rng.low), rng.high)


def show_bar(bar: Any, fraction: float | None) -> None:
    """A progress bar at ``fraction`` of [0, 1] (clipped), or hidden (None); a handle is
    only written when it changes (each write is a websocket message)."""
    if fraction is None:
        if bar.visible:
            bar.visible = False
        return
    bar.value = float(min(max(fraction, 0.0), 1.0) * 100.0)
    if not bar.visible:
        bar.visible = True
