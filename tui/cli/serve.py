"""``tabrl-tui serve``: the lab in web browsers, one app per tab (textual-serve).

Safe to run on a shared machine: nobody gets in without the token the server prints (page,
websocket and downloads answer 403 without it), at most ``--max-users`` apps run at once,
closing a tab ends its app's process (killed if it does not quit), and stopping the
server ends them all. Files the app writes reach the browser as downloads.

textual-serve is an optional extra: ``pip install "tabrl[serve]"``.
"""

from __future__ import annotations

import argparse
import asyncio
import html
import ipaddress
import secrets
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tui.cli.options import PROG, Parser, fail

SERVE = f"{PROG} serve"
COOKIE = "tabrl_token"
LOOPBACK_NAMES = {"localhost", "localhost.localdomain", "ip6-localhost"}
STOP_TIMEOUT = 3.0
"""seconds an app gets to quit after its tab closed before its process is killed"""


def is_loopback(host: str) -> bool:
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def build_parser() -> argparse.ArgumentParser:
    from tui.cli.app_options import add_app_options

    parser = Parser(
        prog=SERVE,
        description="Serve the lab to web browsers: every tab gets its own app, started with "
                    "the app options given here (tabrl-tui serve --preset cliff puts everyone "
                    "on Example 6.6).")
    net = parser.add_argument_group("server")
    net.add_argument("--host", default="127.0.0.1",
                     help="the address to listen on (default 127.0.0.1: this machine only)")
    net.add_argument("--port", default="8000", help="the port (default 8000)")
    net.add_argument("--max-users", default="20", metavar="N",
                     help="apps running at once, at most (default 20)")
    net.add_argument("--token", help="the token the URL must carry (default: a random one)")
    net.add_argument("--no-token", action="store_true",
                     help="let anyone in without a token (only on a loopback host)")
    add_app_options(parser)
    return parser


def _int(flag: str, text: str, low: int, high: int) -> int:
    try:
        value = int(text)
    except ValueError:
        value = low - 1
    if not low <= value <= high:
        fail(f"{flag} must be an integer in [{low}, {high}], got {text!r}", SERVE)
    return value


def app_command(argv: Sequence[str]) -> str:
    """The shell command each tab's app runs (``exec``: the app is the process)."""
    return "exec " + shlex.join([sys.executable, "-m", "tui", *argv])


def app_argv(args: argparse.Namespace, raw: Sequence[str]) -> list[str]:
    """The app options of the serve command line, checked as the app checks them."""
    from tui.cli.app_options import build_parser as app_parser

    serve_only = {"--host", "--port", "--max-users", "--token"}
    out: list[str] = []
    items = list(raw)
    i = 0
    while i < len(items):
        item = items[i]
        key = item.split("=", 1)[0]
        if key in serve_only:
            i += 1 if "=" in item else 2
            continue
        if item == "--no-token":
            i += 1
            continue
        out.append(item)
        i += 1
    parsed = app_parser().parse_args(out)  # (exits 2 with one line for a bad one)
    if parsed.print_scenario:
        fail("--print-scenario prints, it does not serve: tabrl-tui --print-scenario ...", SERVE)
    if parsed.load is not None:
        from tui.cli.app_options import load_lab

        load_lab(parsed)  # a teacher's lab file must open, before anyone connects
        position = out.index("--load") if "--load" in out else -1
        if position >= 0:
            out[position + 1] = str(Path(out[position + 1]).resolve())
        else:
            out = [str(Path(a.split("=", 1)[1]).resolve()) if a.startswith("--load=") else a
                   for a in out]
    else:
        from tui.cli.app_options import app_config

        app_config(parsed)  # (a learner's file named here must load, before anyone connects)
    return [_absolute_file(a) for a in out]


def _absolute_file(item: str) -> str:
    """``file:PATH...`` (or ``--agent=file:PATH...``) with PATH made absolute: a learner's
    own agent, named by the person who started the server, and only by them (nothing a
    browser sends names a file: the app's forms offer no way to)."""
    prefix = "--agent=" if item.startswith("--agent=") else ""
    spec = item[len(prefix):]
    if not spec.startswith("file:"):
        return item
    from tui.lab.learner import split_target

    target, comma, rest = spec[len("file:"):].partition(",")
    path, cls = split_target(target)
    named = str(path.resolve()) + ("" if cls is None else f":{cls}")
    return f"{prefix}file:{named}{comma}{rest}"


def serve_main(argv: Sequence[str]) -> None:
    raw = list(argv)
    args = build_parser().parse_args(raw)
    port = _int("--port", args.port, 1, 65535)
    max_users = _int("--max-users", args.max_users, 1, 1000)
    host = args.host
    if not host.strip():
        fail("--host needs an address: 127.0.0.1 for this machine only, 0.0.0.0 for every "
             "network it is on", SERVE)
    if args.no_token and args.token:
        fail("--token and --no-token: give one of them", SERVE)
    if args.no_token and not is_loopback(host):
        fail(f"--no-token is allowed only on a loopback host (127.0.0.1, ::1, localhost), "
             f"not {host}: anyone who can reach it would get in", SERVE)
    if args.token is not None and (len(args.token) < 8 or not args.token.isprintable()
                                   or any(c in args.token for c in " /?#&%")):
        fail("--token must be at least 8 characters, without spaces, / ? # & or %", SERVE)
    try:
        import textual_serve.server  # noqa: F401
    except ImportError:
        fail('serve needs textual-serve, an optional extra: pip install "tabrl[serve]"', SERVE)
    check_address(host, port)
    command = app_command(app_argv(args, raw))
    token = None if args.no_token else (args.token or secrets.token_urlsafe(16))
    try:
        make_server(command, host=host, port=port, token=token, max_users=max_users).serve()
    except OSError as exc:  # (taken between the check and the server's own bind)
        fail(f"--host {host} --port {port}: cannot listen there: {exc.strerror or exc}", SERVE)


def check_address(host: str, port: int) -> None:
    """The server can listen at host:port (one line naming the option if not), before
    anything is printed: a link to a server that never started misleads a room."""
    import errno
    import socket

    if not host.strip():
        fail("--host needs an address: 127.0.0.1 for this machine only, 0.0.0.0 for every "
             "network it is on", SERVE)
    try:
        found = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError):
        fail(f"--host {host}: no such host (the name does not resolve)", SERVE)
    family, kind, proto, _, address = found[0]
    with socket.socket(family, kind, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # (as the server does)
        try:
            probe.bind(address)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                fail(f"--port {port}: another program listens at {host}:{port}: pick another "
                     f"--port", SERVE)
            if exc.errno == errno.EADDRNOTAVAIL:
                fail(f"--host {host}: not an address of this machine (127.0.0.1 for this "
                     f"machine only, 0.0.0.0 for every network it is on)", SERVE)
            if exc.errno == errno.EACCES:
                fail(f"--port {port}: only the system may listen below 1024: pick a port from "
                     f"1024 up", SERVE)
            fail(f"--host {host} --port {port}: cannot listen there: {exc.strerror or exc}",
                 SERVE)


def _page(title: str, text: str) -> str:
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
            f"</title></head><body style='background:#0c181f;color:#e8e8e8;font-family:"
            f"monospace;padding:3em'><h1>{html.escape(title)}</h1><p>{html.escape(text)}</p>"
            f"</body></html>")


def make_server(command: str, *, host: str, port: int, token: str | None,
                max_users: int) -> Any:
    """textual-serve's Server with :class:`LabRules` (textual-serve imported only here)."""
    from textual_serve.server import Server

    class LabServer(LabRules, Server):
        """textual-serve's Server with a token, a room size and no orphaned apps."""

    return LabServer(command, host=host, port=port, token=token, max_users=max_users)


class LabRules:
    """What the lab's server adds to textual-serve's (a mixin, before its Server)."""

    # set by textual-serve's Server
    command: str
    host: str
    port: int
    templates_path: Path
    statics_path: Path
    download_manager: Any

    def __init__(self, command: str, *, host: str, port: int, token: str | None,
                 max_users: int) -> None:
        super().__init__(command, host=host, port=port, title="tabrl")  # type: ignore[call-arg]
        self.token = token
        self.max_users = max_users
        self.services: set[Any] = set()

    # -- who gets in ---------------------------------------------------------------------
    def _allowed(self, request: Any) -> bool:
        if self.token is None:
            return True
        given = request.query.get("token") or request.cookies.get(COOKIE) or \
            request.match_info.get("token", "")
        return secrets.compare_digest(str(given), self.token)

    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        base = f"http://{host}:{self.port}/"
        return base if self.token is None else f"{base}?token={self.token}"

    async def _make_app(self) -> Any:
        import aiohttp_jinja2
        import jinja2
        from aiohttp import web

        app = web.Application()
        aiohttp_jinja2.setup(app, loader=jinja2.FileSystemLoader(self.templates_path))
        app.add_routes([
            web.get("/", self.handle_index, name="index"),
            web.get("/ws", self.handle_websocket, name="websocket-bare"),
            web.get("/ws/{token}", self.handle_websocket, name="websocket"),
            web.get("/download/{key}", self.handle_download, name="download"),
            web.static("/static", self.statics_path, show_index=False, name="static"),
        ])
        app.on_startup.append(self.on_startup)
        app.on_shutdown.append(self.on_shutdown)
        return app

    async def handle_index(self, request: Any) -> Any:
        from aiohttp import web

        if not self._allowed(request):
            return web.Response(status=403, content_type="text/html", text=_page(
                "tabrl: no entry", "This lab needs the link with its token: ask whoever "
                "started it (tabrl-tui serve prints it)."))
        if len(self.services) >= self.max_users:
            return web.Response(status=503, content_type="text/html", text=_page(
                "tabrl: the room is full", f"All {self.max_users} places are taken. Try "
                "again when someone closes their tab."))
        import aiohttp_jinja2

        context = await self._index_context(request)
        response = aiohttp_jinja2.render_template("app_index.html", request, context)
        if self.token is not None:
            response.set_cookie(COOKIE, self.token, httponly=True, samesite="Strict")
        return response

    async def _index_context(self, request: Any) -> dict[str, Any]:
        base = f"http://{request.host}"
        ws_path = "/ws" if self.token is None else f"/ws/{self.token}"
        return {
            "font_size": 16,
            "app_websocket_url": f"ws://{request.host}{ws_path}",
            "config": {"static": {"url": f"{base}/static/"}},
            "application": {"name": "tabrl"},
        }

    async def handle_download(self, request: Any) -> Any:
        from aiohttp import web

        if not self._allowed(request):
            raise web.HTTPForbidden(text="no entry without the lab's token")
        return await super().handle_download(request)  # type: ignore[misc]

    async def handle_websocket(self, request: Any) -> Any:
        from aiohttp import web
        from textual_serve.app_service import AppService

        if not self._allowed(request):
            raise web.HTTPForbidden(text="no entry without the lab's token")
        if len(self.services) >= self.max_users:
            raise web.HTTPServiceUnavailable(text="the room is full")
        websocket = web.WebSocketResponse(heartbeat=15)
        width = _size(request.query.get("width"), 80)
        height = _size(request.query.get("height"), 24)
        service = None
        try:
            await websocket.prepare(request)
            service = AppService(self.command, write_bytes=websocket.send_bytes,
                                 write_str=websocket.send_str,
                                 close=websocket.close,  # type: ignore[arg-type]
                                 download_manager=self.download_manager, debug=False)
            self.services.add(service)
            await service.start(width, height)
            await self._process_messages(websocket, service)  # type: ignore[attr-defined]
        except asyncio.CancelledError:
            await websocket.close()
        finally:
            if service is not None:
                await self._end(service)
        return websocket

    async def _end(self, service: Any) -> None:
        """Stop an app: ask it to quit; its process is killed if it has not ended within
        STOP_TIMEOUT, whatever the asking is stuck on (a full pipe, a busy app)."""
        process = getattr(service, "_process", None)
        killer = asyncio.get_running_loop().call_later(STOP_TIMEOUT, _kill, process)
        try:
            await service.stop()
        except Exception:  # noqa: BLE001 - ending it regardless
            pass
        finally:
            killer.cancel()
        _kill(process)
        if process is not None:
            try:
                await asyncio.wait_for(process.wait(), STOP_TIMEOUT)
            except asyncio.TimeoutError:
                pass
        self.services.discard(service)

    def serve(self, debug: bool = False) -> None:
        """textual-serve's ``serve``, saying where to go once the server listens (its
        own prints nothing, and the link printed before the bind led to no server)."""
        import signal

        from aiohttp import web

        self.debug = debug
        self.initialize_logging()
        loop = asyncio.new_event_loop()
        try:
            loop.add_signal_handler(signal.SIGINT, self.request_exit)  # type: ignore[attr-defined]
            loop.add_signal_handler(signal.SIGTERM, self.request_exit)  # type: ignore[attr-defined]
        except NotImplementedError:  # pragma: no cover - not on Linux
            pass
        web.run_app(self._make_app(), host=self.host, port=self.port, handle_signals=False,
                    loop=loop, print=lambda *_: self.announce())

    async def on_startup(self, app: Any) -> None:
        """Nothing to say yet (textual-serve's prints its logo): :meth:`announce` speaks once
        the server listens."""

    def announce(self) -> None:
        where = "this machine only" if is_loopback(self.host) else \
            f"anyone who can reach {self.host}:{self.port} on the network, with the link"
        print(f"{SERVE}: serving the lab to {where}; at most {self.max_users} at once", flush=True)
        print(f"{SERVE}: open {self.url()}", flush=True)
        print(f"{SERVE}: Ctrl+C stops the server and every app", flush=True)

    async def on_shutdown(self, app: Any) -> None:
        await asyncio.gather(*(self._end(s) for s in list(self.services)))

    def initialize_logging(self) -> None:
        import logging

        logging.basicConfig(level="WARNING", format="%(message)s")


def _kill(process: Any) -> None:
    if process is not None and process.returncode is None:
        try:
            process.kill()
        except ProcessLookupError:
            pass


def _size(text: str | None, default: int) -> int:
    try:
        return max(10, min(int(text or default), 1000))
    except ValueError:
        return default
