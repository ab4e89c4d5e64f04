"""``./scripts/serve-remote.sh``: Debian's nginx in front of ``workbench serve`` with HTTPS and
a login. A raw HTTP client and a raw websocket handshake see 401 without the right
credentials, the page and a websocket upgrade (answered by viser behind the proxy) with them,
and plain HTTP sent to https://; bad input is one line naming the flag, exit 2, nothing
running; two real Chromium browsers log in over HTTPS (the self-signed certificate ignored)
and keep their own sessions; SIGTERM or Ctrl-C stops nginx and the workbench.

Needs Debian's nginx (``./scripts/test.sh`` installs it): without it the server tests skip
locally and fail when ``CI`` is set; the bad-input tests run either way.
"""

from __future__ import annotations

import base64
import http.client
import os
import queue
import shutil
import signal
import socket
import ssl
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from browser_support import (ARGS, CHROMIUM, METRICS, OUT, PLOT_DATA, PLOTLY_LOG, TIMEOUT_MS,
                             number_box, plotly_log, require_browser, script_errors,
                             wait_until)

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "serve-remote.sh"
STATE = ROOT / ".workbench-state" / "remote"
USER = "teacher"
PASSWORD = "correct horse: battery staple"
"""Spaces and a colon: the whole first line of the password file is the password."""
START_TIMEOUT_S = 120.0


def _require_nginx() -> None:
    if shutil.which("nginx") or Path("/usr/sbin/nginx").exists():
        return
    why = "the remote tests need Debian's nginx (apt-get install nginx; ./scripts/test.sh does)"
    if os.environ.get("CI"):
        pytest.fail(why)
    pytest.skip(why)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["WORKBENCH_PYTHON"] = sys.executable  # this checkout, with the test run's packages
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env["WORKBENCH_ENGINE_PROCESSES"] = "1"  # two cores serve the browsers, nginx and tests
    return env


def _password_file(folder: Path, text: str = PASSWORD + "\nignored second line\n") -> Path:
    path = folder / "password.txt"
    path.write_text(text)
    return path


def _certificate(folder: Path, name: str) -> tuple[Path, Path]:
    crt, key = folder / f"{name}.crt", folder / f"{name}.key"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2",
                    "-subj", f"/CN={name}", "-keyout", str(key), "-out", str(crt)],
                   check=True, capture_output=True)
    return crt, key


# -- processes -------------------------------------------------------------------------------
def _proc_stat(pid: int) -> tuple[str, int] | None:
    """(state, parent pid) of a process, None when it is gone."""
    try:
        tail = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return None
    return tail[0], int(tail[1])


def _alive(pid: int) -> bool:
    stat = _proc_stat(pid)
    return stat is not None and stat[0] != "Z"


def _descendants(pid: int) -> dict[int, str]:
    """Every live process below ``pid``, with its command line."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (stat := _proc_stat(int(entry.name))):
            parents[int(entry.name)] = stat[1]
    found, frontier = {}, [pid]
    while frontier:
        parent = frontier.pop()
        for child, ppid in parents.items():
            if ppid == parent and child not in found:
                try:
                    cmd = Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ")
                except OSError:
                    continue
                found[child] = cmd.decode(errors="replace").strip()
                frontier.append(child)
    return {p: c for p, c in found.items() if _alive(p)}


def _processes_naming(text: str) -> list[str]:
    """Command lines that contain ``text`` (pgrep -f)."""
    out = subprocess.run(["pgrep", "-a", "-f", text], capture_output=True, text=True)
    return out.stdout.splitlines()


def _refused(port: int, host: str = "127.0.0.1") -> bool:
    try:
        with socket.create_connection((host, port), timeout=5):
            return False
    except ConnectionRefusedError:
        return True


@dataclass
class Remote:
    """A running ``serve-remote.sh``: its process, port, the URL line and the workbench's
    own port behind nginx; ``stdout``/``stderr`` collect everything it printed."""
    proc: subprocess.Popen
    port: int
    url: str = ""
    inner_port: int = 0
    stdout: list[str] = field(default_factory=list)
    stderr: list[str] = field(default_factory=list)

    @property
    def run_dir(self) -> Path:
        return STATE / str(self.port)

    def output(self) -> str:
        return "".join(self.stdout + self.stderr)


def _start(port: int, password_file: Path, *extra: str, cwd: Path | None = None) -> Remote:
    """Start the script (from ``cwd``, where relative paths in the flags are) and wait for
    its URL line."""
    proc = subprocess.Popen([str(SCRIPT), "--port", str(port), "--user", USER,
                             "--password-file", str(password_file), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env(), cwd=cwd,
                            start_new_session=True)  # its own process group: Ctrl-C below
    remote, lines = Remote(proc, port), queue.Queue()

    def pump(stream, into):
        for line in stream:
            into.append(line)
            lines.put(line)
        lines.put(None)

    for stream, into in ((proc.stdout, remote.stdout), (proc.stderr, remote.stderr)):
        threading.Thread(target=pump, args=(stream, into), daemon=True).start()
    deadline, ended = time.monotonic() + START_TIMEOUT_S, 0
    while not remote.url:
        try:
            line = lines.get(timeout=max(0.1, deadline - time.monotonic()))
        except queue.Empty:
            line = None
        if line is None:
            ended += 1
            if ended == 2 or time.monotonic() > deadline:
                _stop(remote, signal.SIGTERM)
                raise AssertionError(f"serve-remote.sh did not serve:\n{remote.output()}")
            continue
        if line.startswith("appendage workbench, remote: https://"):
            remote.url = line.split()[3]
            remote.inner_port = int(line.split("workbench on http://127.0.0.1:")[1].split(";")[0])
    return remote


def _stop(remote: Remote, how: signal.Signals, *, group: bool = False) -> int:
    if remote.proc.poll() is None:
        if group:
            os.killpg(remote.proc.pid, how)  # what a terminal's Ctrl-C does
        else:
            remote.proc.send_signal(how)
    try:
        return remote.proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(remote.proc.pid, signal.SIGKILL)
        remote.proc.wait()
        raise AssertionError("serve-remote.sh did not stop within 60 s") from None


@pytest.fixture(scope="module")
def remote(tmp_path_factory):
    _require_nginx()
    folder = tmp_path_factory.mktemp("remote")
    _password_file(folder)
    r = _start(_free_port(), Path("password.txt"), cwd=folder)  # the caller's relative path
    yield r
    _stop(r, signal.SIGTERM)
    shutil.rmtree(r.run_dir, ignore_errors=True)  # its logs and config; the port was random


# -- raw HTTP --------------------------------------------------------------------------------
def _tls() -> ssl.SSLContext:
    ctx = ssl.create_default_context()
    ctx.check_hostname = False
    ctx.verify_mode = ssl.CERT_NONE  # the self-signed certificate
    return ctx


def _basic(user: str, password: str) -> dict[str, str]:
    token = base64.b64encode(f"{user}:{password}".encode()).decode()
    return {"Authorization": f"Basic {token}"}


def _get(port: int, headers: dict[str, str] | None = None) -> tuple[int, dict, bytes]:
    conn = http.client.HTTPSConnection("127.0.0.1", port, context=_tls(), timeout=30)
    try:
        conn.request("GET", "/", headers=headers or {})
        r = conn.getresponse()
        return r.status, dict(r.getheaders()), r.read()
    finally:
        conn.close()


def _ws_handshake(port: int, headers: dict[str, str] | None = None) -> tuple[int, dict, str]:
    """A raw websocket opening handshake on the HTTPS port; (status, headers, the key sent)."""
    import viser

    key = base64.b64encode(os.urandom(16)).decode()
    lines = ["GET / HTTP/1.1", f"Host: 127.0.0.1:{port}", "Upgrade: websocket",
             "Connection: Upgrade", f"Sec-WebSocket-Key: {key}", "Sec-WebSocket-Version: 13",
             f"Sec-WebSocket-Protocol: viser-v{viser.__version__}",
             *(f"{k}: {v}" for k, v in (headers or {}).items())]
    with socket.create_connection(("127.0.0.1", port), timeout=30) as raw, \
            _tls().wrap_socket(raw, server_hostname="localhost") as s:
        s.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        data = b""
        while b"\r\n\r\n" not in data:
            chunk = s.recv(4096)
            if not chunk:
                break
            data += chunk
    head = data.split(b"\r\n\r\n", 1)[0].decode("latin-1").split("\r\n")
    status = int(head[0].split()[1])
    return status, {k.lower(): v.strip() for k, v in (h.split(":", 1) for h in head[1:])}, key


def test_no_or_wrong_credentials_are_401_for_the_page_and_the_websocket(remote):
    for headers in (None, _basic(USER, "wrong"), _basic("someone", PASSWORD),
                    _basic(USER, PASSWORD.split(":")[0])):
        status, got, body = _get(remote.port, headers)
        assert status == 401, (headers, status)
        assert got.get("WWW-Authenticate", "").startswith("Basic"), got
        assert b"viser" not in body.lower()
        status, got, _ = _ws_handshake(remote.port, headers)
        assert status == 401, (headers, status, got)
        assert "sec-websocket-accept" not in got


def test_the_right_credentials_open_the_page_and_the_websocket(remote):
    import viser

    status, _, body = _get(remote.port, _basic(USER, PASSWORD))
    assert status == 200
    assert b"<html" in body.lower() and b"viser" in body.lower()  # viser's page, via nginx
    status, got, key = _ws_handshake(remote.port, _basic(USER, PASSWORD))
    assert status == 101, got
    from websockets.utils import accept_key  # viser's websocket library

    assert got["sec-websocket-accept"] == accept_key(key)
    # viser chose the subprotocol: the upgrade went through to the workbench
    assert got["sec-websocket-protocol"] == f"viser-v{viser.__version__}"


def test_plain_http_on_the_port_is_sent_to_https(remote):
    conn = http.client.HTTPConnection("127.0.0.1", remote.port, timeout=30)
    conn.request("GET", "/some/page?x=1")
    r = conn.getresponse()
    body = r.read()
    conn.close()
    assert r.status in (301, 302, 307, 308), r.status
    assert r.getheader("Location") == f"https://127.0.0.1:{remote.port}/some/page?x=1"
    assert b"viser" not in body.lower()


def test_the_workbench_stays_on_127_0_0_1_behind_the_proxy(remote):
    assert remote.url.startswith("https://") and remote.url.endswith(f":{remote.port}/")
    assert remote.inner_port != remote.port
    with socket.create_connection(("127.0.0.1", remote.inner_port), timeout=5):
        pass  # it serves on the loopback interface…
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.connect(("192.0.2.1", 9))  # no packet is sent: only picks the outgoing interface
        lan = probe.getsockname()[0]
    assert not lan.startswith("127."), "this machine has no non-loopback IPv4 address"
    assert _refused(remote.inner_port, lan)  # …and on no other


def test_the_password_is_stored_only_hashed_and_never_printed(remote):
    lines = (remote.run_dir / "htpasswd").read_text().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{USER}:$6$")
    assert (remote.run_dir / "htpasswd").stat().st_mode & 0o077 == 0
    for path in STATE.rglob("*"):
        if path.is_file():
            assert PASSWORD.encode() not in path.read_bytes(), path
    assert PASSWORD not in remote.output()
    # the self-signed certificate is the one served, and it is said to be self-signed
    served = ssl.get_server_certificate(("127.0.0.1", remote.port))
    assert ssl.PEM_cert_to_DER_cert(served) == ssl.PEM_cert_to_DER_cert(
        (STATE / "selfsigned.crt").read_text())
    assert "self-signed" in remote.output()


# -- bad input -------------------------------------------------------------------------------
def _bad_cases(tmp: Path) -> dict[str, tuple[list[str], str]]:
    """name → (the flags after the script, the flag its one line must name)."""
    good = _password_file(tmp)
    empty, blank = tmp / "empty.txt", tmp / "blank.txt"
    empty.write_text("")
    blank.write_text("\nsecond line\n")
    garbage = tmp / "garbage.pem"
    garbage.write_text("not a certificate\n")
    crt, key = _certificate(tmp, "one")
    _, other_key = _certificate(tmp, "two")
    user = ["--user", USER]
    pw = ["--password-file", str(good)]
    return {
        "unknown flag": ([*user, *pw, "--bogus", "1"], "--bogus"),
        "flag without a value": ([*user, *pw, "--port"], "--port"),
        "no port": ([*user, *pw], "--port"),
        "port not a number": (["--port", "https", *user, *pw], "--port"),
        "port out of range": (["--port", "70000", *user, *pw], "--port"),
        "no user": (["--port", "{port}", *pw], "--user"),
        "user with a colon": (["--port", "{port}", "--user", "a:b", *pw], "--user"),
        "no password file": (["--port", "{port}", *user], "--password-file"),
        "missing password file": (["--port", "{port}", *user, "--password-file",
                                   str(tmp / "nope.txt")], "--password-file"),
        "empty password file": (["--port", "{port}", *user, "--password-file", str(empty)],
                                "--password-file"),
        "blank first line": (["--port", "{port}", *user, "--password-file", str(blank)],
                             "--password-file"),
        "cert without key": (["--port", "{port}", *user, *pw, "--cert", str(crt)], "--key"),
        "key without cert": (["--port", "{port}", *user, *pw, "--key", str(key)], "--cert"),
        "missing cert": (["--port", "{port}", *user, *pw, "--cert", str(tmp / "no.crt"),
                          "--key", str(key)], "--cert"),
        "cert not a certificate": (["--port", "{port}", *user, *pw, "--cert", str(garbage),
                                    "--key", str(key)], "--cert"),
        "key not a key": (["--port", "{port}", *user, *pw, "--cert", str(crt),
                           "--key", str(garbage)], "--key"),
        "key of another certificate": (["--port", "{port}", *user, *pw, "--cert", str(crt),
                                        "--key", str(other_key)], "--key"),
        "busy port": (["--port", "{port}", *user, *pw], "--port"),
    }


def test_bad_input_is_one_line_naming_the_flag_exit_2_and_nothing_running(tmp_path):
    cases = _bad_cases(tmp_path)
    for name, (args, flag) in cases.items():
        port = _free_port()
        busy = socket.socket() if name == "busy port" else None
        if busy:
            busy.bind(("0.0.0.0", port))
            busy.listen()
        try:
            out = subprocess.run([str(SCRIPT), *(a.replace("{port}", str(port)) for a in args)],
                                 capture_output=True, text=True, env=_env(), timeout=60)
            lines = out.stderr.strip().splitlines()
            assert out.returncode == 2, (name, out.returncode, out.stderr)
            assert len(lines) == 1 and lines[0].startswith(f"error: {flag}: "), (name, lines)
            assert out.stdout == "" and PASSWORD not in out.stderr, name
            assert not _processes_naming(str(STATE / str(port))), name
            assert busy or _refused(port), name
        finally:
            if busy:
                busy.close()


# -- real browsers ---------------------------------------------------------------------------
def _wait_stable(page, script: str, seconds: float = 2.0) -> str:
    """``script``'s value once it has not changed for ``seconds``."""
    value, since = page.evaluate(script), time.monotonic()
    deadline = since + TIMEOUT_MS / 1000
    while time.monotonic() - since < seconds:
        assert time.monotonic() < deadline, "the page never settled"
        page.wait_for_timeout(250)
        now = page.evaluate(script)
        if now != value:
            value, since = now, time.monotonic()
    return value


def test_two_browsers_log_in_over_https_and_keep_their_own_sessions(remote):
    sync_playwright = require_browser()
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    OUT.mkdir(exist_ok=True)
    stamp = f"{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}"
    shots = [OUT / f"remote-{who}-{stamp}.png" for who in ("first", "second")]
    url = f"https://127.0.0.1:{remote.port}/"
    errors: list[list[str]] = [[], []]
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        try:
            pages = []
            for mine in errors:  # own contexts: own cookies, storage and login
                context = browser.new_context(
                    ignore_https_errors=True, viewport={"width": 1100, "height": 720},
                    http_credentials={"username": USER, "password": PASSWORD})
                page = context.new_page()
                page.set_default_timeout(TIMEOUT_MS)
                page.on("pageerror", lambda exc, mine=mine: mine.append(str(exc)))
                page.add_init_script(PLOTLY_LOG)
                pages.append(page)
            for page in pages:
                page.goto(url)
            for page in pages:
                page.locator('canvas[data-engine^="three.js"]').first.wait_for(state="attached")
                page.wait_for_function(f"() => ({METRICS})().length > 0")
                page.wait_for_function(f"() => ({PLOT_DATA})().length > 10")
                try:  # software WebGL redraws every frame of playback: pause it
                    page.get_by_role("button", name="Pause").dispatch_event("click",
                                                                            timeout=5000)
                except PlaywrightTimeout:
                    pass  # it has finished playing meanwhile
            first, second = pages
            plot_before, metrics_before = _wait_stable(first, PLOT_DATA), first.evaluate(METRICS)
            second_plot = _wait_stable(second, PLOT_DATA)

            box = number_box(first, "Q·x")
            box.fill("-0.5")  # log₁₀ weight: Q[x] = 0.316
            box.press("Enter")
            first.wait_for_function(f"before => ({PLOT_DATA})() !== before", arg=plot_before)
            first.wait_for_function(f"before => ({METRICS})() !== before", arg=metrics_before)
            second.wait_for_timeout(3000)  # had it shared the session, it would have changed
            for page, shot in zip(pages, shots):
                page.screenshot(path=str(shot))
            assert second.evaluate(PLOT_DATA) == second_plot
            assert number_box(second, "Q·x").input_value() == "0"
            assert number_box(first, "Q·x").input_value() == "-0.5"
            logs = [plotly_log(page) for page in pages]
        finally:
            browser.close()
    for mine, log in zip(errors, logs):
        assert not script_errors(mine, log), (mine, log)
    assert all(shot.exists() and shot.stat().st_size > 10_000 for shot in shots)


# -- stopping --------------------------------------------------------------------------------
@pytest.mark.parametrize("how", ["SIGTERM", "Ctrl-C"])
def test_sigterm_or_ctrl_c_stops_nginx_and_the_workbench(tmp_path, how):
    _require_nginx()
    crt, key = _certificate(tmp_path, "given")  # and with a certificate of one's own
    r = _start(_free_port(), _password_file(tmp_path), "--cert", str(crt), "--key", str(key))
    try:
        assert _get(r.port, _basic(USER, PASSWORD))[0] == 200
        served = ssl.get_server_certificate(("127.0.0.1", r.port))
        assert ssl.PEM_cert_to_DER_cert(served) == ssl.PEM_cert_to_DER_cert(crt.read_text())
        assert "self-signed" not in r.output()
        children = _descendants(r.proc.pid)
        assert any("nginx: master" in c for c in children.values()), children
        assert any("workbench serve" in c for c in children.values()), children
    finally:
        rc = (_stop(r, signal.SIGTERM) if how == "SIGTERM"
              else _stop(r, signal.SIGINT, group=True))
    assert rc == 0, r.output()
    wait_until(lambda: not any(_alive(p) for p in children), 10, "the children to end")
    assert _refused(r.port) and _refused(r.inner_port)
    assert not _processes_naming(str(r.run_dir))
    assert PASSWORD not in r.output()
    shutil.rmtree(r.run_dir, ignore_errors=True)
