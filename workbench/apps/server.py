"""``workbench serve``: the browser workbench on a local viser server.

Binds 127.0.0.1 unless ``--host`` says otherwise; prints the URL; when the port is taken,
viser moves to the next free one and this says which. The browser that opens
``/?presenter=TOKEN`` is the class's presenter (``--presenter-token TOKEN``, else
``$WORKBENCH_PRESENTER_TOKEN``, else a random token printed with the presenter's URL); every
other browser may follow it (:mod:`workbench.apps.gui.classroom`).
"""

from __future__ import annotations

import argparse
import ipaddress
import os
import re
import secrets
import signal
import sys
import time
from typing import Any

from models import ConfigError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080
DEFAULT_ENGINE_PROCESSES = 2
ENGINE_PROCESSES_ENV = "WORKBENCH_ENGINE_PROCESSES"
"""Overrides ``serve``'s default for ``--engine-processes`` (e.g. 0 to compare benches)."""
MAX_ENGINE_PROCESSES = 64
PRESENTER_TOKEN_ENV = "WORKBENCH_PRESENTER_TOKEN"
"""The presenter's token when ``--presenter-token`` is not given."""
PRESENTER_TOKEN = re.compile(r"[A-Za-z0-9._~-]{8,128}")
"""A token: 8 to 128 characters that a URL carries as they are (letters, digits, . _ ~ -)."""


def engine_processes(flag: int | None) -> int:
    """``--engine-processes`` if given, else ``$WORKBENCH_ENGINE_PROCESSES`` if set (and not
    empty), else :data:`DEFAULT_ENGINE_PROCESSES`.

    Raises
    ------
    ConfigError
        Naming the variable when it is used and is not a whole number in [0, 64].
    """
    if flag is not None:
        return flag
    raw = os.environ.get(ENGINE_PROCESSES_ENV, "").strip()
    if not raw:
        return DEFAULT_ENGINE_PROCESSES
    try:
        n = int(raw)
    except ValueError:
        n = -1
    if not 0 <= n <= MAX_ENGINE_PROCESSES:
        raise ConfigError(f"${ENGINE_PROCESSES_ENV}", f"must be a whole number in [0, "
                          f"{MAX_ENGINE_PROCESSES}] (worker processes; 0: in the server), "
                          f"got {raw[:40]!r}")
    return n


def presenter_token(flag: str | None) -> tuple[str, str]:
    """(token, where it came from: "--presenter-token", "$WORKBENCH_PRESENTER_TOKEN" or
    "random"): the flag if given, else the variable if set (and not empty), else a random
    token (16 URL-safe characters).

    Raises
    ------
    ConfigError
        Naming the flag or the variable when the token is not 8 to 128 of the characters
        letters, digits, ``.``, ``_``, ``~`` and ``-``.
    """
    if flag is not None:
        token, source = flag, "--presenter-token"
    else:
        token, source = os.environ.get(PRESENTER_TOKEN_ENV, "").strip(), \
            f"${PRESENTER_TOKEN_ENV}"
        if not token:
            return secrets.token_urlsafe(12), "random"
    if not PRESENTER_TOKEN.fullmatch(token):
        raise ConfigError(source, f"must be 8 to 128 characters of letters, digits, '.', "
                          f"'_', '~' and '-' (it goes into the presenter's URL), got "
                          f"{len(token)} characters")
    return token, source


def start(*, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, verbose: bool = False,
          engine_processes: int = 0, presenter_token: str | None = None) -> tuple[Any, Any]:
    """Start a viser server with the workbench on it; returns ``(server, app)``.

    Parameters
    ----------
    host : str
        Interface to bind; ``0.0.0.0`` shares the workbench on the network.
    port : int
        Preferred port (0: any free one); a busy port is replaced by the next free one,
        read back with ``server.get_port()``.
    engine_processes : int
        Worker processes for the sessions' engine runs (``workbench serve``: 2); 0 runs
        them in the server's threads (the default here: in-process tests stay light).
    presenter_token : str, optional
        The token of the presenter's URL ``/?presenter=TOKEN`` (None: a random one, read
        back as ``app.classroom.token``).
    """
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ConfigError("--port", f"must be a whole number in [0, 65535], got {port!r}")
    if not isinstance(host, str) or not host:
        raise ConfigError("--host", "must be a host name or address, e.g. 127.0.0.1")
    if isinstance(engine_processes, bool) or not isinstance(engine_processes, int) or \
            not 0 <= engine_processes <= MAX_ENGINE_PROCESSES:
        raise ConfigError("--engine-processes", f"must be a whole number in [0, "
                          f"{MAX_ENGINE_PROCESSES}], got {engine_processes!r}")
    import viser

    from .gui import WorkbenchApp

    try:
        server = viser.ViserServer(host=host, port=port, label="appendage workbench",
                                   verbose=verbose)
    except OSError as exc:
        raise ConfigError("--host", f"cannot listen on {host}:{port}: {exc.strerror or exc}"
                          ) from None
    return server, WorkbenchApp(server, engine_processes=engine_processes,
                                presenter_token=presenter_token)


def is_loopback(host: str) -> bool:
    """Whether ``host`` names this machine's loopback interface only."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a host name: it may resolve to a public interface


def exposure_warning(host: str, port: int) -> str:
    """What ``serve`` says when it is reachable from other machines."""
    return (f"WARNING: the workbench is bound to {host}, not 127.0.0.1: anyone who can reach "
            f"port {port} on this machine can use it (there is no login). To work on a remote "
            f"machine, keep the default and forward the port instead: "
            f"ssh -L {port}:127.0.0.1:{port} <this host>")


class _Stopped(Exception):
    """SIGTERM arrived."""


def _stop_on_signal(signum: int, frame: Any) -> None:
    raise _Stopped()


def presenter_line(base_url: str, token: str, source: str) -> str:
    """What ``serve`` says about the presenter: the URL with a random token in it, or
    where to put the token the teacher chose (never echoed)."""
    if source == "random":
        return (f"presenter: {base_url}/?presenter={token}  (a random token, new at every "
                f"start; --presenter-token or ${PRESENTER_TOKEN_ENV} keeps one); students "
                "open the plain URL and tick Follow presenter")
    return (f"presenter: {base_url}/?presenter=<the token of {source}>; students open the "
            "plain URL and tick Follow presenter")


def _cmd_serve(args: argparse.Namespace) -> int:
    token, source = presenter_token(args.presenter_token)
    server, app = start(host=args.host, port=args.port,
                        engine_processes=engine_processes(args.engine_processes),
                        presenter_token=token)
    port = server.get_port()
    if args.port not in (0, port):
        print(f"port {args.port} is busy; using port {port} instead", file=sys.stderr)
    shown = "127.0.0.1" if args.host in ("0.0.0.0", "::", "") else args.host
    local = is_loopback(args.host)
    scope = "only this machine can connect" if local else "other machines can connect"
    print(f"appendage workbench: http://{shown}:{port}  (bound to {args.host}: {scope}; "
          "Ctrl-C stops)", flush=True)
    print(presenter_line(f"http://{shown}:{port}", token, source), flush=True)
    if not local:
        print(exposure_warning(args.host, port), file=sys.stderr, flush=True)
    # SIGTERM (a service manager, `kill`) stops as cleanly as Ctrl-C: the sessions end and
    # the engine's worker processes are shut down, not left to the resource tracker.
    signal.signal(signal.SIGTERM, _stop_on_signal)
    try:
        while True:
            time.sleep(3600)
    except (KeyboardInterrupt, _Stopped):
        pass
    finally:
        app.stop()
        server.stop()
    return 0


def add_serve_parser(subparsers: Any) -> None:
    """Add ``workbench serve [--host 127.0.0.1] [--port 8080] [--engine-processes 2]
    [--presenter-token TOKEN]``."""
    p = subparsers.add_parser("serve", help="start the browser workbench (viser)")
    p.add_argument("--host", default=DEFAULT_HOST,
                   help="interface to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT,
                   help="port (default 8080; a busy port moves to the next free one)")
    p.add_argument("--engine-processes", type=int, default=None, metavar="N",
                   help="worker processes for the engine runs of the sessions, 0 to 64 (0: "
                   f"in the server process). Default: ${ENGINE_PROCESSES_ENV} if set, which "
                   f"must then be a whole number in [0, 64] (anything else is an error), "
                   f"else {DEFAULT_ENGINE_PROCESSES}")
    p.add_argument("--presenter-token", default=None, metavar="TOKEN",
                   help="the browser that opens /?presenter=TOKEN is the class's presenter, "
                   "whom the other browsers may follow (8 to 128 letters, digits, . _ ~ -). "
                   f"Default: ${PRESENTER_TOKEN_ENV} if set, else a random token printed "
                   "with the presenter's URL")
    p.set_defaults(func=_cmd_serve)
