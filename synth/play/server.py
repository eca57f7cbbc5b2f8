"""The local web server of ``synth play``: the standard library's threading HTTP server, the page
shipped in ``synth/play/static/`` and a small JSON interface.

    GET  /                 the page (static/index.html)
    GET  /static/NAME      one of the page's own files, by exact name; nothing else is served
    GET  /api/map          the map, the game grid, k and K (once per page load)
    GET  /api/state        the game's state (a reload or a new tab picks the game up here)
    POST /api/move         {"move": "up" | "down" | "left" | "right" | "stay"}: one round
    POST /api/reset        {}: a new game

Every answer is JSON except the page and its files.  A malformed message (not JSON, not an
object, an unknown key or direction, a body over 4 KiB) is answered 400 with ``{"error": ...}``;
a move the target cannot make, 409 with the error and the unchanged state; an unknown path,
404.  Nothing a client sends can stop the server: each request is handled on its own thread, and
a client that goes away mid-request (a closed tab) only ends its own thread.  The server binds
127.0.0.1 unless told otherwise.
"""

from __future__ import annotations

import json
import mimetypes
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources

from synth.play.session import IllegalMove, PlaySession

MAX_BODY = 4096


def static_files() -> dict[str, tuple[bytes, str]]:
    """The page's own files by URL path, read once from the package."""
    root = resources.files("synth.play") / "static"
    out = {}
    for entry in root.iterdir():
        if entry.is_file() and not entry.name.startswith("."):
            kind = mimetypes.guess_type(entry.name)[0] or "application/octet-stream"
            if kind.startswith("text/") or kind == "application/javascript":
                kind += "; charset=utf-8"
            out[f"/static/{entry.name}"] = (entry.read_bytes(), kind)
    out["/"] = out["/static/index.html"]
    return out


class BadMessage(ValueError):
    """A request body that is not a well-formed message."""


def parse_message(body: bytes, allowed: set[str]) -> dict:
    """The JSON object of a request body, with no keys but ``allowed``."""
    try:
        msg = json.loads(body.decode("utf-8")) if body.strip() else {}
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BadMessage(f"the message is not JSON: {exc}") from None
    except RecursionError:  # a deeply nested array: json recurses per level
        raise BadMessage("the message is nested too deeply") from None
    if not isinstance(msg, dict):
        raise BadMessage("the message must be a JSON object")
    unknown = sorted(set(msg) - allowed)
    if unknown:
        raise BadMessage(f"unknown key {unknown[0]!r} (expected: {', '.join(sorted(allowed))})")
    return msg


def make_handler(session: PlaySession, files: dict[str, tuple[bytes, str]]):
    class Handler(BaseHTTPRequestHandler):
        server_version = "synth-play"
        protocol_version = "HTTP/1.1"

        def log_message(self, format: str, *args) -> None:  # noqa: A002 - the stdlib's name
            pass  # quiet: the terminal shows the URL and errors only

        def _send(self, status: int, body: bytes, kind: str) -> None:
            self.send_response(status)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.send_header("X-Content-Type-Options", "nosniff")
            self.end_headers()
            self.wfile.write(body)

        def _json(self, status: int, obj: dict) -> None:
            self._send(status, json.dumps(obj).encode(), "application/json")

        def _body(self) -> bytes:
            length = self.headers.get("Content-Length")
            if length is None:
                return b""
            try:
                n = int(length)
            except ValueError:
                raise BadMessage("Content-Length is not a number") from None
            if n < 0 or n > MAX_BODY:
                raise BadMessage(f"the message is over {MAX_BODY} bytes")
            body = self.rfile.read(n)
            if len(body) < n:  # the client closed before sending the whole body
                raise BadMessage(f"the message was cut: {len(body)} of the {n} bytes its "
                                 "Content-Length announces")
            return body

        def do_GET(self) -> None:  # noqa: N802 - the stdlib's name
            path = self.path.split("?", 1)[0]
            if path in files:
                body, kind = files[path]
                self._send(HTTPStatus.OK, body, kind)
            elif path == "/api/state":
                self._json(HTTPStatus.OK, session.state())
            elif path == "/api/map":
                self._json(HTTPStatus.OK, session.map_info())
            else:
                self._json(HTTPStatus.NOT_FOUND, {"error": f"no such page: {path}"})

        def do_POST(self) -> None:  # noqa: N802 - the stdlib's name
            path = self.path.split("?", 1)[0]
            try:
                body = self._body()
                if path == "/api/move":
                    msg = parse_message(body, {"move"})
                    move = msg.get("move")
                    if not isinstance(move, str):
                        raise BadMessage('expected {"move": "up|down|left|right|stay"}')
                    try:
                        self._json(HTTPStatus.OK, session.move(move))
                    except KeyError:
                        raise BadMessage(f"unknown move {move!r} (up, down, left, right, "
                                         "stay)") from None
                elif path == "/api/reset":
                    parse_message(body, set())
                    self._json(HTTPStatus.OK, session.reset())
                else:
                    self._json(HTTPStatus.NOT_FOUND, {"error": f"no such action: {path}"})
            except BadMessage as exc:
                self.close_connection = True
                self._json(HTTPStatus.BAD_REQUEST, {"error": str(exc)})
            except IllegalMove as exc:
                self._json(HTTPStatus.CONFLICT, {"error": str(exc), "state": session.state()})
            except (BrokenPipeError, ConnectionResetError):
                raise
            except Exception as exc:  # a bug: answer it, keep serving
                self.close_connection = True
                self._json(HTTPStatus.INTERNAL_SERVER_ERROR,
                           {"error": f"internal error: {type(exc).__name__}: {exc}"})

        def do_HEAD(self) -> None:  # noqa: N802 - the stdlib's name
            """GET's status and headers without the body."""
            path = self.path.split("?", 1)[0]
            if path in files:
                status, body, kind = HTTPStatus.OK, files[path][0], files[path][1]
            elif path in ("/api/state", "/api/map"):
                status, kind = HTTPStatus.OK, "application/json"
                body = json.dumps(session.state() if path == "/api/state"
                                  else session.map_info()).encode()
            else:
                status, body, kind = HTTPStatus.NOT_FOUND, b"", "application/json"
            self.send_response(status)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()

        def do_PUT(self) -> None:  # noqa: N802
            self.send_response(HTTPStatus.METHOD_NOT_ALLOWED)
            body = json.dumps({"error": "GET, HEAD or POST only"}).encode()
            self.send_header("Allow", "GET, HEAD, POST")
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        do_DELETE = do_PATCH = do_PUT  # noqa: N815

    return Handler


class PlayServer(ThreadingHTTPServer):
    """The server of one :class:`PlaySession`; ``url`` is where to point a browser."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, session: PlaySession, host: str = "127.0.0.1", port: int = 0) -> None:
        import socket

        self.session = session
        if ":" in host:  # an IPv6 address (::1, ::)
            self.address_family = socket.AF_INET6
        super().__init__((host, port), make_handler(session, static_files()))

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        shown = f"[{host}]" if ":" in str(host) else host
        return f"http://{shown}:{port}/"

    def handle_error(self, request, client_address) -> None:
        """A client that went away (a closed tab) ends its own request quietly."""
        import sys

        exc = sys.exc_info()[1]
        if isinstance(exc, (BrokenPipeError, ConnectionResetError, TimeoutError)):
            return
        super().handle_error(request, client_address)
