"""The web server of ``radhar drive``: HTTP for the page's own files, a WebSocket per page.

* ``GET /`` gives the page, ``GET /static/<name>`` its script and style sheet -- only
  the files of :data:`STATIC_FILES`, read once at start; every other path is 404, so
  nothing outside the package's ``static`` folder can be reached (no directory
  traversal, no listing).
* ``GET /ws`` opens the page's WebSocket (refused, 403, when the ``Origin`` header names
  another site than the one serving the page, so that no other web page can drive or
  record through it). While the server listens on a loopback address, every request
  whose ``Host`` is not a loopback name is refused (403), against DNS rebinding.
* Each page gets its own :class:`~radhar.web.session.DriveSession` (its own episode),
  stepped at the episode's tick (100 Hz) by an asyncio task, and ``state`` messages at
  :data:`PUSH_HZ`. Several pages run side by side, up to ``max_pages``.
* Every page message passes :func:`radhar.web.protocol.parse_message` before anything
  acts on it; a bad one is dropped and logged (logger ``radhar.web``, at most
  :data:`LOG_BURST` lines per page per :data:`LOG_WINDOW` seconds, the rest counted),
  and the connection stays up. More than :data:`RATE_LIMIT` messages a second are
  dropped too.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import logging
import signal
import sys
import time
import webbrowser
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import Any, Union
from urllib.parse import urlsplit

from aiohttp import WSMsgType, web

import radhar
from radhar import sim

from . import frames
from .protocol import MAX_MESSAGE_BYTES, POLICY_COMPONENTS, MessageError, parse_message
from .session import JOYSTICK_TIMEOUT, Catalogue, DriveSession, ReplaySession

__all__ = ["PUSH_HZ", "STATIC_FILES", "DriveServer"]

log = logging.getLogger("radhar.web")

#: The page's files: name -> content type. Nothing else is served.
STATIC_FILES: dict[str, str] = {
    "index.html": "text/html; charset=utf-8",
    "app.js": "text/javascript; charset=utf-8",
    "style.css": "text/css; charset=utf-8",
}
STATIC_DIR = Path(__file__).resolve().parent / "static"
#: State messages per second to each page [Hz].
PUSH_HZ = 25.0
#: State messages per second once an episode has ended [Hz].
IDLE_PUSH_HZ = 2.0
#: Most ticks stepped at once to catch up after a stall; beyond, the drive slows down.
MAX_CATCH_UP = 10
#: Page messages per second accepted (a token bucket of twice as many).
RATE_LIMIT = 200.0
#: Log lines about dropped messages per page per window, and the window [s].
LOG_BURST = 20
LOG_WINDOW = 10.0
#: Messages larger than this are skipped unread as they arrive (:mod:`radhar.web.frames`),
#: those between MAX_MESSAGE_BYTES and this are read and refused; both are dropped and
#: logged, and the page stays connected [bytes].
FRAME_LIMIT = 64 * 1024

_HEADERS = {
    "X-Content-Type-Options": "nosniff",
    "Content-Security-Policy": "default-src 'self'; connect-src 'self'; img-src 'self' data: blob:; "
    "frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
}

Session = Union[DriveSession, ReplaySession]

#: Host names of this machine's loopback addresses.
_LOOPBACK_NAMES = frozenset({"127.0.0.1", "localhost", "::1"})


def _host_name(host: str) -> str:
    """The name of a ``Host`` header value or an address, without the port and brackets."""
    if host.startswith("["):
        return host[1:].split("]", 1)[0]
    if host.count(":") == 1:
        return host.split(":", 1)[0].lower()
    return host.lower()


class _Page:
    """One connected page: its socket, its session, its message budget."""

    def __init__(self, ws: web.WebSocketResponse, sid: str, session: Session) -> None:
        self.ws = ws
        self.sid = sid
        self.session: Session = session
        self.tokens = 2 * RATE_LIMIT
        self.tokens_at = time.monotonic()
        self.logged = 0
        self.log_window = time.monotonic()
        self.suppressed = 0
        self.dropped = 0
        self.clock_reset = True
        self.outbox: list[dict[str, Any]] = []

    def allow(self) -> bool:
        now = time.monotonic()
        self.tokens = min(2 * RATE_LIMIT, self.tokens + (now - self.tokens_at) * RATE_LIMIT)
        self.tokens_at = now
        if self.tokens < 1:
            return False
        self.tokens -= 1
        return True

    def drop(self, reason: str) -> None:
        """Counts and logs (within the page's log budget) a dropped message."""
        self.dropped += 1
        now = time.monotonic()
        if now - self.log_window > LOG_WINDOW:
            if self.suppressed:
                log.warning("page %s: %d more messages dropped", self.sid, self.suppressed)
            self.log_window, self.logged, self.suppressed = now, 0, 0
        if self.logged < LOG_BURST:
            self.logged += 1
            log.warning("page %s: dropped message: %s", self.sid, reason)
        else:
            self.suppressed += 1


class _OfferedLogs(Collection[str]):
    """The catalogue's log names as a collection whose ``in`` does not list the folder
    (every page message is checked against it, 30 joystick messages a second)."""

    def __init__(self, catalogue: Catalogue) -> None:
        self.catalogue = catalogue

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and self.catalogue.offers_log(name)

    def __iter__(self) -> Iterator[str]:
        return iter(self.catalogue.log_names())

    def __len__(self) -> int:
        return len(self.catalogue.log_names())


async def _send(page: _Page, msg: dict[str, Any]) -> None:
    """Sends one message as strict JSON (a NaN here is a bug: logged, the message skipped)."""
    try:
        text = json.dumps(msg, allow_nan=False, separators=(",", ":"))
    except ValueError as e:
        log.error("page %s: %s message not sent: %s", page.sid, msg.get("type"), e)
        return
    await page.ws.send_str(text)


class DriveServer:
    """The server: the catalogue, the shared collision table, the pages.

    :param catalogue: scenarios, logs and benchmark episodes offered.
    :param scenario: the scenario a new page drives (a catalogue name).
    :param policy: the policy a new page drives under (checked by the caller).
    :param seed: seed of every episode.
    :param replay: a name of ``catalogue.log_names()`` that new pages start replaying.
    :param max_pages: most pages connected at once; more are refused (503).
    """

    def __init__(
        self,
        catalogue: Catalogue,
        scenario: str,
        policy: str,
        *,
        seed: int = 0,
        replay: str | None = None,
        max_pages: int = 8,
        table: radhar.CollisionTable | None = None,
    ) -> None:
        self.catalogue = catalogue
        self.scenario = scenario
        self.policy = policy
        self.seed = seed
        self.replay = replay
        self.max_pages = max_pages
        self.table = table or sim.default_table()
        self.pages: dict[str, _Page] = {}
        #: Answer only requests for a loopback host name (set by :meth:`serve` for a loopback address).
        self.loopback_only = False
        self._ids = itertools.count(1)
        self.static = {name: (STATIC_DIR / name).read_bytes() for name in STATIC_FILES}
        self.app = self._make_app()

    def _make_app(self) -> web.Application:
        @web.middleware
        async def headers(request: web.Request, handler: Any) -> web.StreamResponse:
            try:
                if self.loopback_only and _host_name(request.host) not in _LOOPBACK_NAMES:
                    # Another name for this machine's address: a DNS-rebinding page, not ours.
                    log.warning("refused a request for host %r (serving loopback only)", request.host[:100])
                    raise web.HTTPForbidden(text="this server answers for 127.0.0.1 and localhost only")
                response: web.StreamResponse = await handler(request)
            except web.HTTPException as e:
                e.headers.update(_HEADERS)
                raise
            if not response.prepared:
                response.headers.update(_HEADERS)
            return response

        app = web.Application(client_max_size=16 * 1024, middlewares=[headers])
        app.router.add_get("/", self._index)
        app.router.add_get("/static/{name}", self._static)
        app.router.add_get("/ws", self._websocket)
        return app

    # ------------------------------------------------------------------------ HTTP

    async def _index(self, request: web.Request) -> web.Response:
        return web.Response(body=self.static["index.html"], content_type="text/html", charset="utf-8")

    async def _static(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if name not in STATIC_FILES or name == "index.html":
            log.info("404 %s", request.path[:200])
            raise web.HTTPNotFound()
        return web.Response(body=self.static[name], headers={"Content-Type": STATIC_FILES[name]})

    # ------------------------------------------------------------------- WebSocket

    def _hello(self, page: _Page) -> dict[str, Any]:
        table = self.table
        logs, refused = self.catalogue.logs()
        return {
            "type": "hello",
            "version": radhar.__version__,
            "session": page.sid,
            "scenarios": self.catalogue.scenario_names(),
            "scenario": self.scenario,
            "policy": self.policy,
            "policy_components": list(POLICY_COMPONENTS),
            "logs": logs,
            "logs_refused": refused,
            "can_record": self.catalogue.logs_dir is not None,
            "paths": [[round(float(x), 5) for x in row] for row in table.paths.array],
            "max_force": float(sim.default_config()["haptic"]["max_force"]),
            "joystick_timeout": JOYSTICK_TIMEOUT,
            "max_message_bytes": MAX_MESSAGE_BYTES,
        }

    async def _websocket(self, request: web.Request) -> web.StreamResponse:
        origin = request.headers.get("Origin")
        if origin is not None and urlsplit(origin).netloc != request.host:
            log.warning("refused a WebSocket from origin %r (serving %r)", origin[:100], request.host[:100])
            raise web.HTTPForbidden(text="cross-origin WebSocket refused")
        if len(self.pages) >= self.max_pages:
            log.warning("refused a page: %d pages are connected (--max-pages)", len(self.pages))
            raise web.HTTPServiceUnavailable(text="too many pages connected")
        # aiohttp's own limit stays above FRAME_LIMIT: what the filter passes, it reads.
        ws = web.WebSocketResponse(max_msg_size=2 * FRAME_LIMIT, heartbeat=30.0, compress=False)
        await ws.prepare(request)
        sid = str(next(self._ids))
        session: Session = DriveSession(
            self.catalogue, self.scenario, self.policy, self.table, seed=self.seed, session_id=sid
        )
        page = _Page(ws, sid, session)
        # No await since prepare(): no frame has reached aiohttp's reader unfiltered.
        if not frames.install(
            request,
            FRAME_LIMIT,
            lambda size: page.drop(
                f"message of {size} bytes is larger than {FRAME_LIMIT} bytes (skipped unread)"
            ),
        ):
            log.warning(
                "page %s: messages over %d bytes will close the connection (aiohttp's reader)",
                sid,
                FRAME_LIMIT,
            )
        self.pages[sid] = page
        log.info("page %s connected (%d open)", sid, len(self.pages))
        page.outbox.append(self._hello(page))
        if self.replay is not None:
            try:
                await self._start_replay(page, self.replay, 1.0)
            except (ValueError, OSError) as e:
                log.warning("page %s: replay of %s failed: %s", sid, self.replay, e)
                page.outbox.append({"type": "notice", "level": "error", "text": f"replay: {e}"[:500]})
        task = asyncio.create_task(self._run(page))
        try:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    await self._receive(page, msg.data)
                elif msg.type == WSMsgType.BINARY:
                    page.drop("binary frames are not part of the protocol")
                elif msg.type == WSMsgType.ERROR:
                    log.warning("page %s: connection error: %s", sid, ws.exception())
                    break
        finally:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
            page.session.close()
            del self.pages[sid]
            log.info("page %s closed (%d messages dropped, %d open)", sid, page.dropped, len(self.pages))
        return ws

    async def _receive(self, page: _Page, data: str) -> None:
        if not page.allow():
            page.drop(f"more than {RATE_LIMIT:g} messages per second")
            return
        session = page.session
        try:
            msg = parse_message(
                data, scenarios=self.catalogue.scenario_files, logs=_OfferedLogs(self.catalogue)
            )
        except MessageError as e:
            page.drop(str(e))
            return
        kind = msg["type"]
        try:
            if kind == "joystick":
                if isinstance(session, DriveSession):
                    session.set_joystick(msg["forward"], msg["turn"], asyncio.get_running_loop().time())
            elif kind == "ping":
                page.outbox.append({"type": "pong", "id": msg["id"]})
            elif kind == "policy":
                if isinstance(session, DriveSession):
                    session.set_policy(msg["policy"])
                    log.info("page %s: policy %s", page.sid, msg["policy"])
            elif kind == "scenario":
                await self._drive(page, msg["scenario"])
            elif kind == "reset":
                await self._drive(page, session.scenario_name if isinstance(session, DriveSession) else None)
            elif kind == "drive":
                if not isinstance(session, DriveSession):
                    await self._drive(page, None)
            elif kind == "record":
                if isinstance(session, DriveSession):
                    if msg["on"]:
                        session.start_recording()
                        page.outbox.append(session.recording_message())
                    elif not session.close_recording():  # (closing queues its own messages)
                        page.outbox.append(session.recording_message())
            elif kind == "replay":
                await self._start_replay(page, msg["log"], msg.get("speed", 1.0))
            elif kind == "replay_control" and isinstance(session, ReplaySession):
                session.control(msg["action"], msg.get("speed"))
        except (ValueError, OSError) as e:  # ConfigError, EpisodeLogError, a full disk, ...
            log.warning("page %s: %s failed: %s", page.sid, kind, e)
            page.outbox.append({"type": "notice", "level": "error", "text": f"{kind}: {e}"[:500]})
        except Exception as e:  # a bug: logged whole, the page told, the connection kept
            log.exception("page %s: %s failed", page.sid, kind)
            text = f"{kind}: internal error ({type(e).__name__}); see the server's log"
            page.outbox.append({"type": "notice", "level": "error", "text": text})
        finally:
            self._collect(page, session)

    @staticmethod
    def _collect(page: _Page, session: Session) -> None:
        """Moves what `session` has to tell the page (a recording ended, ...) to its outbox."""
        if session.outbox:
            page.outbox.extend(session.outbox)
            session.outbox.clear()

    async def _drive(self, page: _Page, scenario: str | None) -> None:
        old = page.session
        policy = old.policy if isinstance(old, DriveSession) else self.policy
        name = scenario or (old.scenario_name if isinstance(old, DriveSession) else None) or self.scenario
        loop = asyncio.get_running_loop()
        if scenario is not None and isinstance(old, DriveSession) and scenario != old.scenario_name:
            why = f"the scenario was switched to {scenario}"
        elif isinstance(old, DriveSession):
            why = "the episode was reset"
        else:
            why = "a new drive began"
        try:
            old.close(why)
        finally:
            self._collect(page, old)
        page.session = await loop.run_in_executor(
            None,
            lambda: DriveSession(
                self.catalogue, name, policy, self.table, seed=self.seed, session_id=page.sid
            ),
        )
        page.clock_reset = True
        log.info("page %s: driving %s under %s", page.sid, name, policy)

    async def _start_replay(self, page: _Page, name: str, speed: float) -> None:
        loop = asyncio.get_running_loop()
        replay = await loop.run_in_executor(
            None, lambda: ReplaySession.open(self.catalogue, name, speed=speed)
        )
        old = page.session
        try:
            old.close("a replay began")
        finally:
            self._collect(page, old)
        page.session = replay
        self._collect(page, replay)
        page.clock_reset = True
        log.info("page %s: replaying %s (%d ticks)", page.sid, name, len(replay.ticks))

    async def _run(self, page: _Page) -> None:
        """Steps the page's session in real time and pushes its state."""
        loop = asyncio.get_running_loop()
        ws = page.ws
        next_tick = next_push = last = loop.time()
        try:
            while not ws.closed:
                now = loop.time()
                session = page.session
                if page.clock_reset:
                    next_tick = next_push = last = now
                    page.clock_reset = False
                if isinstance(session, DriveSession):
                    n = 0
                    while next_tick <= now and n < MAX_CATCH_UP and session.running:
                        session.tick(now)
                        next_tick += session.dt
                        n += 1
                    if next_tick <= now:  # behind (or ended): drive on slower rather than spiral
                        next_tick = now + session.dt
                else:
                    session.advance(now - last)
                last = now
                if now >= next_push:
                    self._collect(page, session)
                    for msg in page.outbox:
                        await _send(page, msg)
                    page.outbox.clear()
                    if not session.map_sent:
                        await _send(page, session.map_message())
                        session.map_sent = True
                    state = session.state()
                    if state is not None:
                        await _send(page, state)
                    busy = session.running and (isinstance(session, DriveSession) or session.playing)
                    period = 1.0 / (PUSH_HZ if busy else IDLE_PUSH_HZ)
                    next_push = max(next_push + period, now + 0.2 * period)
                    if page.outbox:
                        next_push = now
                wake = (
                    next_push if not isinstance(session, DriveSession) or not session.running else next_tick
                )
                await asyncio.sleep(max(0.0, min(wake, next_push) - loop.time()))
        except (ConnectionResetError, RuntimeError) as e:  # the page went away mid-send
            log.info("page %s: stopped sending: %s", page.sid, e)
        except Exception:  # never let one page's failure go unnoticed
            log.exception("page %s: session failed", page.sid)
            await ws.close()

    # ---------------------------------------------------------------------- serve

    async def serve(
        self,
        host: str = "127.0.0.1",
        port: int = 8765,
        *,
        open_browser: bool = False,
        ready: Any = None,
    ) -> None:
        """Serves until cancelled (Ctrl-C or SIGTERM); prints the page's address first.

        :param ready: called with the address (``http://host:port/``) once listening.
        """
        self.loopback_only = _host_name(host) in _LOOPBACK_NAMES
        runner = web.AppRunner(self.app, access_log=None, handle_signals=False)
        await runner.setup()
        try:
            site = web.TCPSite(runner, host, port)
            await site.start()
            bound = runner.addresses[0]
            shown = f"[{bound[0]}]" if ":" in str(bound[0]) else bound[0]
            url = f"http://{shown}:{bound[1]}/"
            print(f"radhar drive: serving {url} (Ctrl-C to stop)", flush=True)
            if host not in ("127.0.0.1", "localhost", "::1"):
                log.warning("listening on %s: anyone who can reach it can drive and record", host)
            if ready is not None:
                ready(url)
            if open_browser:
                asyncio.get_running_loop().run_in_executor(None, webbrowser.open, url)
            stop = asyncio.Event()
            loop = asyncio.get_running_loop()
            if sys.platform != "win32":
                for sig in (signal.SIGTERM,):
                    loop.add_signal_handler(sig, stop.set)
            await stop.wait()
        finally:
            for page in list(self.pages.values()):
                await page.ws.close()
            await runner.cleanup()


#: The old name of :class:`DriveServer`, kept for one release.
SimServer = DriveServer


def run(
    catalogue: Catalogue,
    scenario: str,
    policy: str,
    *,
    host: str = "127.0.0.1",
    port: int = 8765,
    open_browser: bool = True,
    seed: int = 0,
    replay: str | None = None,
    max_pages: int = 8,
) -> None:
    """Builds the collision table (about 2 s) and serves until Ctrl-C or SIGTERM."""
    server = DriveServer(catalogue, scenario, policy, seed=seed, replay=replay, max_pages=max_pages)
    asyncio.run(server.serve(host, port, open_browser=open_browser))
