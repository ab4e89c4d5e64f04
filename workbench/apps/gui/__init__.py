"""The browser workbench: a thin viser layer over the engine the CLI uses.

:class:`WorkbenchApp` puts one :class:`Session` per browser on a viser server; a session
owns its :class:`Settings`, its last good results and one :class:`Worker` thread, and its
panels (the controls) see it only through :mod:`.protocol`.
"""

from .app import WorkbenchApp
from .session import Session
from .settings import Settings
from .worker import Worker

__all__ = ["Session", "Settings", "Worker", "WorkbenchApp"]
