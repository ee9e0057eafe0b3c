"""`qi` at the edge: the optional import, quiet logging, URLs, and errors as one line.

`qi` (libqi-python) is an optional extra (``pip install -e ".[naoqi]"``); `import_qi()` gives it or
a `UsageError` saying how to install it. Its traps, handled here once: it logs to stdout (the level
is set to errors only), a remote exception arrives as ``RuntimeError("ValueError: …\\n\\nAt: …")``
(`first_line` keeps the message), and a process that opened a session may abort in libqi's exit
(`new_session`, `sessions_opened`).

>>> parse_url("tcp://127.0.0.1:9559")
('127.0.0.1', 9559)
>>> first_line(RuntimeError("ValueError: bad joint\\n\\nAt:\\n  x.py(3)"))
'ValueError: bad joint'
>>> connect_reason(RuntimeError("Connect error: 111: Connecti"))
'connection refused (nothing listens there: is NAOqi or romeo-maze naoqi-sim running?)'
>>> listen_problem("999.1.1.1", 9559)
'999.1.1.1 is not an IP address (four numbers 0…255)'
>>> listen_problem("nonexistent.invalid", 9559)
"unknown host 'nonexistent.invalid'"
"""

from __future__ import annotations

import errno
import ipaddress
import re
import socket

from app.errors import UsageError

_URL = re.compile(r"^tcp://(?P<host>[A-Za-z0-9.\-]+|\[[0-9A-Fa-f:]+\]):(?P<port>[0-9]{1,5})$")


def import_qi():
    """The `qi` module with its logging quietened, or UsageError naming the extra to install."""
    try:
        import qi
    except ImportError:
        raise UsageError("the NAOqi bridge needs the 'qi' package (libqi-python, Python 3.11): "
                         "pip install -e \".[naoqi]\"") from None
    qi.logging.setLevel(qi.logging.ERROR)  # qi logs warnings to stdout otherwise
    return qi


_sessions_opened = False


def new_session(qi):
    """A new `qi.Session()`; from then on `sessions_opened()` is True (see `app.cli.entry`)."""
    global _sessions_opened
    _sessions_opened = True
    return qi.Session()


def sessions_opened() -> bool:
    """Whether this process has opened a qi session: its exit must then skip libqi's C++ teardown,
    which can abort the process ("terminate called without an active exception", SIGABRT) when one
    of its threads is still joinable: 5 of 54 naoqi-sim stops (three at a time) aborted so after a
    clean close, none of 42 once `app.cli.entry` skips that teardown."""
    return _sessions_opened


def parse_url(url: str) -> tuple[str, int]:
    """(host, port) of ``tcp://HOST:PORT``, or UsageError saying what is accepted."""
    m = _URL.match(url) if isinstance(url, str) else None
    if m is None or not 0 < int(m["port"]) < 65536:
        raise UsageError(f"a NAOqi URL is tcp://HOST:PORT (port 1…65535), got {url!r}")
    return m["host"], int(m["port"])


def first_line(exc: BaseException) -> str:
    """The first non-empty line of an exception's message (qi appends the remote traceback)."""
    text = str(exc).strip()
    return text.splitlines()[0].strip() if text else type(exc).__name__


def listen_problem(host: str, port: int) -> str | None:
    """Why `host`:`port` cannot be listened on, found with the socket module before qi tries (qi's own
    error is cut short after "…one of the requested endpoints:"), or None if a test bind succeeds."""
    if host and set(host) <= set("0123456789."):
        try:
            ipaddress.IPv4Address(host)
        except ValueError:
            return f"{host} is not an IP address (four numbers 0…255)"
    try:
        family, _, _, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)[0]
    except (socket.gaierror, UnicodeError):
        return f"unknown host {host!r}"
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as a listener does: TIME_WAIT is no obstacle
        try:
            probe.bind(address)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                return f"port {port} is in use (another naoqi-sim or NAOqi? --port 0 takes a free one)"
            if exc.errno == errno.EADDRNOTAVAIL:
                return f"{host} is not an address of this machine"
            if exc.errno == errno.EACCES:
                return f"permission denied for port {port} (ports below 1024 need root)"
            return exc.strerror or str(exc)
    return None


def listen_reason(exc: BaseException) -> str:
    """qi's reason for a failed listen, when it gives one (its text is often cut after a colon)."""
    message = first_line(exc).rstrip()
    return message if message and not message.endswith(":") else "qi could not listen there (no reason given)"


def connect_reason(exc: BaseException) -> str:
    """Why `Session.connect` failed, in words (qi's message is terse, sometimes cut short)."""
    message = first_line(exc)
    if "111" in message or "refused" in message.lower():
        return "connection refused (nothing listens there: is NAOqi or romeo-maze naoqi-sim running?)"
    if "host not found" in message.lower():
        return "host not found"
    if "timeout" in message.lower():
        return "no answer (timed out)"
    return message
