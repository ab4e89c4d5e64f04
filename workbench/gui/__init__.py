"""The browser workbench: a thin viser layer over the engine the CLI uses.

:class:`WorkbenchApp` puts one :class:`Session` per browser on a viser server; a session
owns its :class:`Settings`, its last good results and one worker thread.
"""

from .app import WorkbenchApp
from .session import Session, Worker
from .settings import Settings

__all__ = ["Session", "Settings", "Worker", "WorkbenchApp"]
