"""radhar drive: the browser simulator's server, its message checks, recording and replay,
and the page in a real browser (Debian's chromium driven by Playwright).

The browser test fails with a clear message when Playwright or chromium is missing
(``make`` installs them); ``RADHAR_NO_BROWSER=1`` skips it instead.
"""

from __future__ import annotations

import argparse
import asyncio
import http.client
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import pytest

aiohttp = pytest.importorskip("aiohttp", reason="radhar drive needs aiohttp (requirements-dev.txt)")

from radhar import web
from radhar.web import add_cli, protocol

START_TIMEOUT = 60.0  # [s]: interpreter, the collision table (about 2 s), the port


#: The ``radhar`` console script beside this interpreter.
SCRIPT = Path(sys.executable).with_name("radhar")


class Server:
    """``python -m radhar.web`` (or `command`, e.g. ``radhar drive``) in a subprocess on a
    free port; its log goes to a file."""

    def __init__(
        self, folder: Path, *extra: str, logs: Path | None = None, command: list[str] | None = None
    ) -> None:
        self.logs = logs or folder / "logs"
        self.stderr_path = folder / "server.log"
        self._stderr = open(self.stderr_path, "w")  # noqa: SIM115 - open while the server runs
        args = [
            *(command or [sys.executable, "-m", "radhar.web"]),
            "--no-browser",
            "--port",
            "0",
            "-v",
            "--logs",
            str(self.logs),
        ]
        self.proc = subprocess.Popen([*args, *extra], stdout=subprocess.PIPE, stderr=self._stderr, text=True)
        line: list[str] = []
        reader = threading.Thread(target=lambda: line.append(self.proc.stdout.readline()), daemon=True)  # type: ignore[union-attr]
        reader.start()
        reader.join(START_TIMEOUT)
        if not line or "serving http://" not in line[0]:
            self.stop()
            raise AssertionError(f"radhar drive did not start: {line!r}\n{self.log()}")
        self.url = line[0].split("serving ", 1)[1].split()[0]
        parts = urlsplit(self.url)
        self.host, self.port = parts.hostname or "127.0.0.1", parts.port or 80

    def log(self) -> str:
        if not self._stderr.closed:
            self._stderr.flush()
        return self.stderr_path.read_text()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._stderr.close()


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    s = Server(tmp_path_factory.mktemp("web"))
    yield s
    s.stop()


def get(server: Server, path: str) -> tuple[int, dict[str, str], bytes]:
    """A GET with the path sent exactly as given (no client-side normalisation)."""
    conn = http.client.HTTPConnection(server.host, server.port, timeout=10)
    conn.putrequest("GET", path, skip_accept_encoding=True)
    conn.endheaders()
    r = conn.getresponse()
    body = r.read()
    conn.close()
    return r.status, {k.lower(): v for k, v in r.getheaders()}, body


async def _states(ws: Any, n: int, timeout: float = 10.0) -> list[dict[str, Any]]:
    """The next `n` state messages (other messages are skipped)."""
    out: list[dict[str, Any]] = []
    end = time.monotonic() + timeout
    while len(out) < n:
        doc = await _next(ws, end)
        if doc["type"] == "state":
            out.append(doc)
    return out


async def _next(ws: Any, end: float) -> dict[str, Any]:
    """The next message before the monotonic time `end`; an error notice fails the test."""
    left = end - time.monotonic()
    if left <= 0:
        raise asyncio.TimeoutError("no such message in time")
    msg = await ws.receive(timeout=left)
    assert msg.type == aiohttp.WSMsgType.TEXT, msg
    doc: dict[str, Any] = json.loads(msg.data)
    assert doc["type"] != "notice", doc
    return doc


async def _until(ws: Any, kind: str, timeout: float = 10.0) -> dict[str, Any]:
    """The next message of type `kind` (others are skipped)."""
    end = time.monotonic() + timeout
    while True:
        doc = await _next(ws, end)
        if doc["type"] == kind:
            return doc


async def _drive(ws: Any, forward: float, seconds: float) -> list[dict[str, Any]]:
    """Holds the deflection for `seconds` [s] (30 messages a second); returns the states seen."""
    states: list[dict[str, Any]] = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        await ws.send_json({"type": "joystick", "forward": forward, "turn": 0.0})
        try:
            msg = await ws.receive(timeout=0.033)
        except asyncio.TimeoutError:
            continue
        doc = json.loads(msg.data)
        if doc["type"] == "state":
            states.append(doc)
    return states


# ---------------------------------------------------------------------------- protocol


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("not json", "malformed JSON"),
        ("[1, 2]", "JSON object"),
        ('{"forward": 0.5}', "type must be"),
        ('{"type": "teleport", "x": 3}', "type must be"),
        ('{"type": "joystick", "forward": NaN, "turn": 0}', "NaN is not allowed"),
        ('{"type": "joystick", "forward": "NaN", "turn": 0}', "must be a number"),
        ('{"type": "joystick", "forward": 1e999, "turn": 0}', "in [-1, 1]"),
        ('{"type": "joystick", "forward": ' + "9" * 400 + ', "turn": 0}', "in [-1, 1]"),
        ('{"type": "joystick", "forward": true, "turn": 0}', "must be a number"),
        ('{"type": "joystick", "forward": 0.5}', "missing field 'turn'"),
        ('{"type": "joystick", "forward": 0.5, "turn": 0, "boost": 9}', "unknown field"),
        ('{"type": "policy", "policy": "haptic+haptic"}', "twice"),
        ('{"type": "policy", "policy": "autopilot"}', "unknown"),
        ('{"type": "scenario", "scenario": "../../etc/passwd"}', "offered names"),
        ('{"type": "replay", "log": "/etc/passwd"}', "offered names"),
        ('{"type": "replay", "log": "a.mcap", "speed": 0}', "speed"),
        ('{"type": "ping", "id": -1}', "integer"),
        ('{"type": "record", "on": 1}', "true or false"),
        ("[" * 3000 + "]" * 3000, "larger than"),
        ("[" * 2000 + "]" * 2000, "malformed JSON"),
        ('{"type": "joystick", "forward": 0.1, "turn": 0.1, "pad": "' + "x" * 5000 + '"}', "larger than"),
        ('{"type": "ping", "id": ' + "[" * 65 + "]" * 65 + "}", "nested deeper than 64 levels"),
    ],
)
def test_bad_messages_are_refused_with_a_reason(text: str, reason: str) -> None:
    with pytest.raises(protocol.MessageError, match=None) as info:
        protocol.parse_message(text, scenarios=["corridor"], logs=["a.mcap"])
    assert reason in str(info.value)


def test_good_messages_come_back_checked() -> None:
    ok = protocol.parse_message('{"type": "joystick", "forward": 1, "turn": -0.25}')
    assert ok == {"type": "joystick", "forward": 1.0, "turn": -0.25}
    assert isinstance(ok["forward"], float)
    assert protocol.parse_message('{"type":"policy","policy":"haptic+safety_limiter"}')["policy"] == (
        "haptic+safety_limiter"
    )
    assert protocol.parse_message('{"type":"scenario","scenario":"corridor"}', scenarios=["corridor"])
    assert protocol.parse_message('{"type":"replay","log":"a.mcap"}', logs=["a.mcap"]) == {
        "type": "replay",
        "log": "a.mcap",
    }
    with pytest.raises(protocol.MessageError):
        protocol.parse_message(b'{"type": "reset"}')


@pytest.mark.parametrize("command", ["drive", "sim"])
def test_the_drive_command_and_its_old_name_parse_its_options(command: str) -> None:
    parser = argparse.ArgumentParser(prog="radhar")
    add_cli(parser.add_subparsers())
    args = parser.parse_args(
        [command, "doorway", "--no-browser", "--port", "0", "--policy", "visual+safety_limiter"]
    )
    assert (args.scenario, args.port, args.no_browser, args.policy) == (
        "doorway",
        0,
        True,
        "visual+safety_limiter",
    )
    assert args.host == "127.0.0.1" and callable(args.handler) and args.prog == f"radhar {command}"
    # Only the old name says it is deprecated.
    assert (args.handler is web.run_drive) == (command == "drive")
    for bad in ([command, "--policy", "autopilot"], [command, "--port", "70000"]):
        with pytest.raises(SystemExit):
            parser.parse_args(bad)


def test_radhar_help_lists_drive_and_marks_sim_a_deprecated_alias(capsys: pytest.CaptureFixture[str]) -> None:
    # Issue 18: "sim" is the simulator (radhar.sim, radhar bench sim); a person drives in
    # the browser with `radhar drive`, and `radhar sim` is its old name for one release.
    from radhar import cli

    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    # The command list: "    NAME   HELP", continuation lines indented further.
    lines = {line.split()[0]: line for line in out.splitlines() if line.startswith("    ") and line[4] != " "}
    assert "drive the simulated wheelchair yourself in the browser" in lines["drive"]
    assert "deprecated alias of 'drive'" in lines["sim"], out
    assert "deprecated" not in lines["drive"]
    assert cli.main(["drive", "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: radhar drive") and "--policy" in out and "deprecated" not in out.lower()
    assert cli.main(["sim", "--help"]) == 0
    assert capsys.readouterr().out.startswith("usage: radhar sim")
    # Without a command, the choices offered name the new one.
    assert cli.main([]) == 2
    err = capsys.readouterr().err
    assert "drive" in err and " sim" not in err.replace("bench sim", "")


@pytest.mark.parametrize("command", ["drive", "sim"])
def test_radhar_sim_still_serves_and_says_on_stderr_that_it_is_deprecated(
    command: str, tmp_path: Path
) -> None:
    s = Server(tmp_path, command=[str(SCRIPT), command])
    try:
        status, _, body = get(s, "/")
        assert status == 200 and b"<title>radhar drive</title>" in body
        assert s.alive()
    finally:
        s.stop()
    log = s.log()
    warned = [line for line in log.splitlines() if line == web.DEPRECATED["sim"]]
    if command == "sim":
        assert len(warned) == 1, log
        assert "'radhar drive'" in warned[0] and "deprecated" in warned[0]
    else:
        assert not warned and "deprecated" not in log, log


# ------------------------------------------------------------------------------ server


def test_only_its_own_files_are_served(server: Server) -> None:
    status, headers, body = get(server, "/")
    assert status == 200 and b"/static/app.js" in body
    assert (
        headers["x-content-type-options"] == "nosniff"
        and "default-src 'self'" in headers["content-security-policy"]
    )
    for name in ("app.js", "style.css"):
        assert get(server, f"/static/{name}")[0] == 200
    for path in (
        "/static/../server.py",
        "/static/..%2fserver.py",
        "/static/%2e%2e/%2e%2e/__init__.py",
        "/../../../../etc/passwd",
        "/static/",
        "/static/session.py",
        "/static/index.html/../../server.py",
        "/server.py",
        "/etc/passwd",
        "/static//etc/passwd",
    ):
        status, _, body = get(server, path)
        assert status == 404, path
        assert b"import" not in body and b"root:" not in body
    assert server.alive()


def test_a_request_for_another_host_name_is_refused(server: Server) -> None:
    """DNS rebinding: a page of another site whose name resolves to 127.0.0.1."""
    conn = http.client.HTTPConnection(server.host, server.port, timeout=10)
    conn.putrequest("GET", "/", skip_host=True)
    conn.putheader("Host", f"attacker.invalid:{server.port}")
    conn.endheaders()
    r = conn.getresponse()
    assert r.status == 403 and b"app.js" not in r.read()
    conn.close()
    assert get(server, "/")[0] == 200


def test_a_websocket_from_another_site_is_refused(server: Server) -> None:
    async def go() -> int:
        async with aiohttp.ClientSession() as s:
            try:
                async with s.ws_connect(server.url + "ws", headers={"Origin": "http://attacker.invalid"}):
                    return 101
            except aiohttp.WSServerHandshakeError as e:
                return e.status

    assert asyncio.run(go()) == 403


def test_hostile_messages_are_dropped_logged_and_the_page_stays_connected(server: Server) -> None:
    hostile = [
        "not json",
        "{",
        "null",
        '{"type": "joystick", "forward": NaN, "turn": 0}',
        '{"type": "joystick", "forward": "NaN", "turn": "Infinity"}',
        '{"type": "joystick", "forward": 1e308, "turn": -1e308}',
        '{"type": "joystick", "forward": ' + "9" * 1000 + ', "turn": 0}',
        '{"type": "shutdown"}',
        '{"type": "scenario", "scenario": "../../../etc/passwd"}',
        '{"type": "replay", "log": "../../../../etc/passwd"}',
        '{"type": "policy", "policy": "haptic; rm -rf /"}',
        '{"type": "joystick", "forward": 0, "turn": 0, "__proto__": {}}',
        "x" * 20000,
        "[" * 3000,
    ]

    sid: list[str] = []

    async def go() -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
        async with aiohttp.ClientSession() as s, s.ws_connect(server.url + "ws") as ws:
            hello = await _until(ws, "hello")
            sid.append(hello["session"])
            assert "corridor" in hello["scenarios"] and len(hello["paths"]) == 1000
            for text in hostile:
                await ws.send_str(text)
            await ws.send_bytes(b"\x00\xff" * 100)
            for k in range(600):  # a flood: dropped, and the log stays short
                await ws.send_str(f'{{"type": "joystick", "forward": {k + 2}, "turn": 0}}')
            before = await _states(ws, 2)
            moved = await _drive(ws, 1.0, 1.0)
            assert not ws.closed
            return before, moved

    before, moved = asyncio.run(go())
    assert moved, "no state after the hostile messages"
    assert moved[-1]["pose"][0] - before[0]["pose"][0] > 0.1, "the chair did not drive on"
    assert server.alive()
    time.sleep(0.2)
    log = server.log()
    ours = [
        line for line in log.splitlines() if line.startswith(f"radhar drive: WARNING page {sid[0]}: dropped")
    ]
    assert len(ours) == 20, log  # the first 20 (LOG_BURST) of the 615 dropped: each reason, then counted
    assert any("in [-1, 1], got 2" in line for line in ours)
    assert f"page {sid[0]} closed (615 messages dropped" in log
    assert "Traceback" not in log


def test_several_pages_drive_their_own_episodes(server: Server) -> None:
    async def go() -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
        url = server.url + "ws"
        async with aiohttp.ClientSession() as s, s.ws_connect(url) as a, s.ws_connect(url) as b:
            await _until(a, "map")
            await _until(b, "map")
            moving = await _drive(a, 1.0, 1.0)
            still = await _states(b, 1)
            while still[-1]["t"] < 0.8:  # what b's episode did meanwhile, in its own time
                still += await _states(b, 1)
            # b switches scenario and policy: a new episode of its own, a joystick under the new policy.
            await b.send_json({"type": "scenario", "scenario": "doorway"})
            m = await _until(b, "map")
            assert m["scenario"] == "doorway" and m["mode"] == "drive" and m["occupancy"]
            await b.send_json({"type": "policy", "policy": "plan_assist+safety_limiter"})
            switched = await _drive(b, 0.5, 0.5)
            assert (
                switched[-1]["scenario"] == "doorway"
                and switched[-1]["policy"] == "plan_assist+safety_limiter"
            )
            assert switched[-1]["t"] < 1.0
            return moving, still

    moving, still = asyncio.run(go())
    assert moving[-1]["pose"][0] > 0.2
    assert abs(still[-1]["pose"][0]) < 0.05, "the second page drove too"


def test_a_drive_is_recorded_and_replayed(server: Server) -> None:
    from radhar.io.episode_log import EpisodeLog

    async def record() -> tuple[dict[str, Any], list[str]]:
        async with aiohttp.ClientSession() as s, s.ws_connect(server.url + "ws") as ws:
            await _until(ws, "map")
            await ws.send_json({"type": "policy", "policy": "visual+safety_limiter"})
            await ws.send_json({"type": "record", "on": True})
            assert (await _until(ws, "recording"))["on"]
            await _drive(ws, 0.8, 0.8)
            await ws.send_json({"type": "record", "on": False})
            logs = await _until(ws, "logs")
            done = await _until(ws, "recording")
            return done, logs["logs"]

    done, logs = asyncio.run(record())
    assert not done["on"] and done["ticks"] > 20 and done["file"] in logs
    log = EpisodeLog.open(server.logs / done["file"])
    assert len(log.ticks) == done["ticks"] and log.meta["driver"]["kind"] == "person"
    assert log.meta["policy"] == "visual+safety_limiter" and len(log.meta["paths"]) == 1000
    assert all(t.get("plans") is not None and len(t["plans"]) == 1000 for t in log.ticks), (
        "radhar learn needs plans"
    )
    assert log.ticks[-1]["pose"][0] > log.ticks[0]["pose"][0] + 0.05

    async def replay() -> tuple[dict[str, Any], list[dict[str, Any]]]:
        async with aiohttp.ClientSession() as s, s.ws_connect(server.url + "ws") as ws:
            await _until(ws, "map")
            await ws.send_json({"type": "replay", "log": done["file"], "speed": 4.0})
            m = await _until(ws, "map")
            states = [d for d in await _states(ws, 12) if d["mode"] == "replay"]
            await ws.send_json({"type": "drive"})
            return m, states

    m, states = asyncio.run(replay())
    assert m["mode"] == "replay" and m["log"] == done["file"] and m["occupancy"] is not None
    assert states and states[-1]["pose"][0] > states[0]["pose"][0] - 1e-9
    assert "free" in states[-1] and "reach" in states[-1]
    assert server.alive()


# ----------------------------------------------------------------------------- browser


def _launch(pw: Any, exe: str) -> Any:
    """Headless chromium `exe` under Playwright `pw`, as a CI container runs it."""
    return pw.chromium.launch(
        executable_path=exe,
        headless=True,
        args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"],
    )


def _chromium() -> tuple[Any, str]:
    """Playwright's sync API and Debian's chromium, or a failure that says what to install."""
    if os.environ.get("RADHAR_NO_BROWSER") == "1":
        pytest.skip("RADHAR_NO_BROWSER=1: the browser test is skipped")
    try:
        from playwright import sync_api
    except ImportError:
        pytest.fail(
            "the browser test needs Playwright: .venv/bin/pip install playwright (or RADHAR_NO_BROWSER=1)"
        )
    exe = os.environ.get("RADHAR_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    if not Path(exe).is_file():
        pytest.fail(
            f"the browser test needs Debian's chromium at {exe}: apt-get install -y chromium (or RADHAR_NO_BROWSER=1)"
        )
    return sync_api, exe


def _wait_attribute(page: Any, name: str, ok: Any, timeout: float = 20.0) -> str:
    """Polls an attribute of the page's body until ``ok(value)``."""
    end = time.monotonic() + timeout
    value = None
    while time.monotonic() < end:
        value = page.get_attribute("body", name)
        if value is not None and ok(value):
            return str(value)
        page.wait_for_timeout(100)
    raise AssertionError(f"body {name} = {value!r} after {timeout} s")


def test_a_person_drives_in_the_browser(server: Server, tmp_path: Path) -> None:
    sync_api, exe = _chromium()
    with sync_api.sync_playwright() as pw:
        browser = _launch(pw, exe)
        try:
            # bypass_csp: Playwright evaluates its waits as strings, which the page's CSP forbids.
            context = browser.new_context(viewport={"width": 1280, "height": 800}, bypass_csp=True)
            errors: list[str] = []
            page = context.new_page()
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(server.url)
            page.wait_for_function(
                "window.radhar && window.radhar.connected && window.radhar.state", timeout=20000
            )
            # A second page, with the CSP in force: read through the DOM only (no eval).
            other = browser.new_context(viewport={"width": 800, "height": 600}).new_page()
            other.on("pageerror", lambda e: errors.append(str(e)))
            other.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            other.goto(server.url)
            _wait_attribute(other, "data-connected", lambda v: v == "1")
            _wait_attribute(other, "data-drawn-paths", lambda v: int(v) > 0)
            start = page.evaluate("window.radhar.state.pose")
            page.bring_to_front()
            page.locator("#world").click()
            page.keyboard.down("ArrowUp")
            page.wait_for_timeout(1500)
            page.keyboard.up("ArrowUp")
            page.wait_for_function(
                f"window.radhar.state.pose[0] > {start[0] + 0.2} && window.radhar.drawnPaths > 0",
                timeout=10000,
            )
            state = page.evaluate("window.radhar.state")
            assert state["mode"] == "drive" and state["status"] == "running"
            assert int(page.get_attribute("body", "data-drawn-paths") or 0) > 0
            assert page.evaluate("window.radhar.frames") > 5
            # The touch joystick: drag up on its display and the deflection follows; let go, it centres.
            box = page.locator("#stick").bounding_box()
            assert box is not None
            cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
            page.mouse.move(cx, cy)
            page.mouse.down()
            page.mouse.move(cx, cy - box["height"] / 3, steps=4)
            page.wait_for_function(
                "window.radhar.joystick[0] > 0.3 && Math.abs(window.radhar.joystick[1]) < 0.1"
            )
            page.mouse.up()
            page.wait_for_function("window.radhar.joystick[0] === 0")
            # Posterior shading draws paths too, and the policy switches from the page.
            page.select_option("#shade", "posterior")
            page.locator("#policy input[value=visual]").check()
            page.wait_for_function(
                "window.radhar.state.policy.includes('visual') && window.radhar.drawnPaths > 0"
            )
            # Hostile text through the page's own socket: dropped, the page stays connected.
            seen = page.evaluate("window.radhar.statesReceived")
            page.evaluate(
                '[\'{\', \'{"type":"joystick","forward":"NaN","turn":0}\', \'{"type":"eval","code":1}\']'
                ".forEach(t => window.radhar.sendRaw(t))"
            )
            page.wait_for_function(f"window.radhar.connected && window.radhar.statesReceived > {seen + 5}")
            page.select_option("#shade", "free")
            page.wait_for_function(f"window.radhar.statesReceived > {seen + 8}")
            shot = Path(os.environ.get("RADHAR_SCREENSHOT", tmp_path / "radhar-drive.png"))
            page.screenshot(path=str(shot))
            data = shot.read_bytes()
            assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
            # The second page drives its own episode: it has not moved.
            other_pose = other.get_attribute("body", "data-pose") or ""
            assert abs(float(other_pose.split(",")[0])) < 0.05, other_pose
            assert other.get_attribute("body", "data-connected") == "1"
            assert not errors, errors
        finally:
            browser.close()
    assert server.alive()


# ------------------------------------------------------------------------------ replay


def _tick(t: float, x: float) -> dict[str, Any]:
    return {
        "t": t,
        "pose": [x, 0.0, 0.0],
        "odom": [x, 0.0, 0.0],
        "velocity": [0.5, 0.0],
        "joystick": [0.5, 0.0],
        "user_command": [0.5, 0.0],
        "command": [0.5, 0.0],
        "intended_plan": -1,
        "status": "running",
        "posture": "upright",
        "people": [],
    }


def test_logs_and_benchmark_episodes_replay_against_the_clock(tmp_path: Path) -> None:
    import numpy as np
    from radhar.io.episode_log import EpisodeLogWriter
    from radhar.web.session import Catalogue, ReplaySession

    given = tmp_path / "given.mcap"
    with EpisodeLogWriter(given, {"scenario": "corridor", "seed": 0, "tick_hz": 10.0}) as w:
        for k in range(11):
            w.write_tick(_tick(0.1 * k, 0.05 * k))
        w.write_event({"t": 0.5, "kind": "goal", "x": 0.25, "y": 0.0, "speed": 0.5, "detail": "halfway"})
    bench = tmp_path / "bench"
    bench.mkdir()
    key = "grid/-/doorway/expert/none/0"
    (bench / "suite.json").write_text(json.dumps({"rows": [{"key": key, "scenario": "doorway"}]}))
    traj = np.array([[0.1 * k, 0.1 * k, 0.0, 0.0] for k in range(20)])
    arrays: dict[str, Any] = {key.replace("/", "__"): traj}
    np.savez_compressed(bench / "trajectories.npz", **arrays)
    (tmp_path / "drives").mkdir()
    (tmp_path / "drives" / "notes.txt").write_text("not offered")
    cat = Catalogue(logs_dir=tmp_path / "drives", replay=[given], bench_dirs=[bench])
    assert cat.log_names() == ["given.mcap", f"bench:{key}"]
    assert cat.log_path("notes.txt") is None and cat.log_path("../given.mcap") is None

    r = ReplaySession.open(cat, "given.mcap", speed=2.0)
    assert r.map_message()["scenario"] == "corridor"
    first = r.state()
    assert first is not None and first["t"] == 0.0 and first["mode"] == "replay"
    r.advance(0.31)  # 0.31 s of wall time at 2x: 0.62 s of the drive, the tick at 0.6 s
    mid = r.state()
    assert mid is not None and mid["t"] == pytest.approx(0.6) and mid["pose"][0] == pytest.approx(0.3)
    assert [e["kind"] for e in mid["events"]] == ["goal"]
    r.control("pause", None)
    r.advance(5.0)
    assert r.state()["t"] == mid["t"]  # type: ignore[index]
    r.control("play", 10.0)
    r.advance(5.0)
    assert r.state()["t"] == 1.0 and not r.playing  # type: ignore[index]

    b = ReplaySession.open(cat, f"bench:{key}")
    assert b.map_message()["scenario"] == "doorway" and b.map_message()["occupancy"] is not None
    b.advance(1.0)
    assert abs(b.state()["pose"][0] - 1.0) < 1e-9  # type: ignore[index]


# ------------------------------------------------------------------- faults (issue 20)


def _raw_mcap(path: Path, messages: list[tuple[str, bytes]]) -> None:
    """An MCAP file of JSON messages (topic, bytes) written with the plain mcap writer."""
    from mcap.writer import Writer

    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        channels: dict[str, int] = {}
        for ns, (topic, data) in enumerate(messages):
            if topic not in channels:
                schema = writer.register_schema("x", "jsonschema", b"{}")
                channels[topic] = writer.register_channel(topic, "json", schema)
            writer.add_message(channels[topic], ns, data, ns)
        writer.finish()


async def _collect(ws: Any, done: Any, timeout: float = 15.0) -> list[dict[str, Any]]:
    """Every message (notices too) up to and including the first for which ``done(msg)``."""
    out: list[dict[str, Any]] = []
    end = time.monotonic() + timeout
    while True:
        left = end - time.monotonic()
        if left <= 0:
            raise asyncio.TimeoutError(f"no such message in time; got {[m['type'] for m in out]}")
        msg = await ws.receive(timeout=left)
        assert msg.type == aiohttp.WSMsgType.TEXT, msg
        doc: dict[str, Any] = json.loads(msg.data)
        out.append(doc)
        if done(doc):
            return out


def _page_lines(server: Server, sid: str, text: str) -> list[str]:
    return [line for line in server.log().splitlines() if f"page {sid}:" in line and text in line]


class RawWebSocket:
    """A WebSocket client that writes frames as given: fragments, sizes and interleaved
    control frames that aiohttp's client does not send."""

    def __init__(self, server: Server) -> None:
        import base64
        import socket

        self.sock = socket.create_connection((server.host, server.port), timeout=15)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(
            f"GET /ws HTTP/1.1\r\nHost: {server.host}:{server.port}\r\nUpgrade: websocket\r\n"
            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n".encode()
        )
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            self.buf += self.sock.recv(65536)
        head, self.buf = self.buf.split(b"\r\n\r\n", 1)
        assert head.startswith(b"HTTP/1.1 101"), head

    def send(self, payload: bytes, opcode: int = 1, *, fin: bool = True) -> None:
        import numpy as np

        mask = os.urandom(4)
        n = len(payload)
        b0 = (0x80 if fin else 0) | opcode
        if n < 126:
            head = bytes([b0, 0x80 | n])
        elif n < 65536:
            head = bytes([b0, 0x80 | 126]) + n.to_bytes(2, "big")
        else:
            head = bytes([b0, 0x80 | 127]) + n.to_bytes(8, "big")
        data = np.frombuffer(payload, np.uint8) ^ np.resize(np.frombuffer(mask, np.uint8), n)
        self.sock.sendall(head + mask + data.tobytes())

    def _read(self, n: int) -> bytes:
        while len(self.buf) < n:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("the server closed the connection")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def receive(self) -> tuple[int, bytes]:
        """The next frame from the server (opcode, payload; the server does not mask)."""
        b0, b1 = self._read(2)
        n = b1 & 0x7F
        if n == 126:
            n = int.from_bytes(self._read(2), "big")
        elif n == 127:
            n = int.from_bytes(self._read(8), "big")
        return b0 & 0x0F, self._read(n)

    def close(self) -> None:
        self.sock.close()


class _Inner:
    """Stands for aiohttp's reader behind the frame filter: keeps what it is fed."""

    def __init__(self) -> None:
        self.data = bytearray()

    def feed_data(self, data: bytes) -> tuple[bool, bytes]:
        self.data += data
        return False, b""

    def feed_eof(self) -> None:
        pass


def _frame(payload: bytes, opcode: int = 1, *, fin: bool = True) -> bytes:
    """A masked client frame (the mask is all zeros: the payload reads as it is)."""
    n = len(payload)
    b0 = (0x80 if fin else 0) | opcode
    size = (
        bytes([0x80 | n])
        if n < 126
        else bytes([0x80 | 126]) + n.to_bytes(2, "big")
        if n < 65536
        else bytes([0x80 | 127]) + n.to_bytes(8, "big")
    )
    return bytes([b0]) + size + b"\0\0\0\0" + payload


@pytest.mark.parametrize("step", [1, 7, 4096, 1 << 30])
def test_the_frame_filter_passes_messages_whole_and_drops_large_ones_whole(step: int) -> None:
    from radhar.web.frames import FrameFilter

    small = _frame(b'{"type": "reset"}')
    fragmented = _frame(b'{"type": ', fin=False) + _frame(b"", 9) + _frame(b'"reset"}', 0)
    ping_only = _frame(b"", 9)
    large = _frame(b"x" * 70_000)
    large_fragments = _frame(b'{"type": "reset"}', fin=False) + b"".join(
        _frame(b" " * 10_000, 0, fin=k == 9) for k in range(10)
    )
    limit_exactly = _frame(b" " * 100)
    wire = small + large + fragmented + large_fragments + limit_exactly + small
    inner, drops = _Inner(), []
    f = FrameFilter(inner, 100, drops.append)
    for k in range(0, len(wire), step):  # however the bytes arrive
        f.feed_data(wire[k : k + step])
    # The control frame inside the fragments is passed at once; the messages whole, in order.
    assert (
        bytes(inner.data)
        == small
        + ping_only
        + _frame(b'{"type": ', fin=False)
        + _frame(b'"reset"}', 0)
        + limit_exactly
        + small
    )
    assert drops == [70_000, 17 + 100_000]


def test_the_frame_filter_passes_protocol_errors_on_to_aiohttp() -> None:
    from radhar.web.frames import FrameFilter

    inner = _Inner()
    f = FrameFilter(inner, 100, lambda n: None)
    orphan = _frame(b"abc", 0)  # a continuation of nothing
    f.feed_data(orphan)
    assert bytes(inner.data) == orphan


def test_a_message_over_the_frame_limit_is_dropped_and_the_page_stays_connected(server: Server) -> None:
    """Frames of 100 KiB, 5 MiB (text) and 200 KiB (binary): each dropped, none read whole."""
    from radhar.web.server import FRAME_LIMIT

    sid: list[str] = []
    padded = '{"type": "ping", "id": 1, "pad": "' + "x" * 100_000 + '"}'

    async def go() -> tuple[dict[str, Any], list[dict[str, Any]], list[dict[str, Any]]]:
        async with aiohttp.ClientSession() as s, s.ws_connect(server.url + "ws", max_msg_size=0) as ws:
            sid.append((await _until(ws, "hello"))["session"])
            await ws.send_str(padded)
            await ws.send_str("x" * (5 << 20))
            await ws.send_bytes(b"\0" * 200_000)
            await ws.send_json({"type": "ping", "id": 2})
            pong = await _until(ws, "pong")
            before = await _states(ws, 1)
            moved = await _drive(ws, 1.0, 1.0)
            assert not ws.closed
            return pong, before, moved

    pong, before, moved = asyncio.run(go())
    assert pong["id"] == 2, "a message over the limit was read"
    assert moved[-1]["pose"][0] - before[0]["pose"][0] > 0.1, "the chair did not drive on"
    time.sleep(0.2)
    dropped = _page_lines(server, sid[0], f"larger than {FRAME_LIMIT} bytes (skipped unread)")
    assert [line.split("message of ")[1].split()[0] for line in dropped] == [
        str(len(padded)),
        str(5 << 20),
        "200000",
    ], server.log()
    assert "Traceback" not in server.log() and server.alive()


def test_fragmented_messages_pass_whole_or_are_dropped_whole(server: Server) -> None:
    """A ping in three fragments with a control ping between them is answered; a ping
    followed by 80 KiB of fragments of spaces (valid JSON if it were cut at the limit)
    is not: it is dropped whole."""
    ws = RawWebSocket(server)
    try:
        ws.send(b'{"type": "pi', fin=False)
        ws.send(b"are you there", 9)  # a control frame between fragments
        ws.send(b'ng", "id"', 0, fin=False)
        ws.send(b": 7}", 0)
        ws.send(b'{"type": "ping", "id": 8}', fin=False)
        for k in range(10):
            ws.send(b" " * 8192, 0, fin=k == 9)
        ws.send(b'{"type": "ping", "id": 9}')
        pongs: list[int] = []
        control = []
        sid = ""
        end = time.monotonic() + 15
        while 9 not in pongs and time.monotonic() < end:
            opcode, payload = ws.receive()
            if opcode == 10:
                control.append(payload)
            elif opcode == 1:
                doc = json.loads(payload)
                sid = doc.get("session", sid)
                if doc["type"] == "pong":
                    pongs.append(doc["id"])
            else:
                raise AssertionError(f"frame {opcode}: {payload[:100]!r}")
    finally:
        ws.close()
    assert control == [b"are you there"] and pongs == [7, 9]
    time.sleep(0.2)
    assert _page_lines(server, sid, f"message of {25 + 10 * 8192} bytes is larger than"), server.log()
    assert "Traceback" not in server.log() and server.alive()


def test_a_log_the_page_cannot_read_is_refused_with_a_notice(server: Server) -> None:
    """Deeply nested JSON, a recording cut in its first chunk, a text file: each replay
    is refused with a notice naming the file; the page stays connected and driving."""
    from radhar.io.episode_log import EpisodeLogWriter

    server.logs.mkdir(exist_ok=True)
    _raw_mcap(
        server.logs / "deep.mcap", [("/episode/meta", b'{"scenario": ' + b"[" * 5000 + b"]" * 5000 + b"}")]
    )
    whole = server.logs.parent / "whole.mcap"
    with EpisodeLogWriter(whole, {"scenario": "corridor"}) as w:
        for k in range(200):
            w.write_tick(_tick(0.01 * k, 0.005 * k))
    (server.logs / "early cut.mcap").write_bytes(whole.read_bytes()[:3000])
    (server.logs / "text.mcap").write_text("not an episode log\n" * 100)
    expected = {
        "deep.mcap": "nested deeper than 64 levels",
        "early cut.mcap": "nothing to recover",
        "text.mcap": "not an MCAP file",
    }

    async def go() -> tuple[dict[str, Any], dict[str, dict[str, Any]], dict[str, Any]]:
        async with aiohttp.ClientSession() as s, s.ws_connect(server.url + "ws") as ws:
            hello = await _until(ws, "hello")
            await _until(ws, "map")  # the drive's
            notices = {}
            for name in expected:
                await ws.send_json({"type": "replay", "log": name})
                got = await _collect(ws, lambda m: m["type"] == "notice")
                assert not [m for m in got if m["type"] == "map"], "a replay began"
                notices[name] = got[-1]
            await ws.send_json({"type": "ping", "id": 3})
            await _until(ws, "pong")
            state = (await _states(ws, 1))[0]
            return hello, notices, state

    hello, notices, state = asyncio.run(go())
    assert set(expected) <= set(hello["logs"]), hello["logs"]
    for name, reason in expected.items():
        n = notices[name]
        assert n["level"] == "error" and name in n["text"] and reason in n["text"], n
    assert state["mode"] == "drive"
    log = server.log()
    assert "Traceback" not in log and log.count("replay failed") >= 3 and server.alive()


def test_the_logs_folder_is_not_left_through_links(tmp_path: Path) -> None:
    """Every .mcap in the folder is offered (a space, a leading dot, any letters) or
    listed with the reason; links, folders and names outside are never opened."""
    from radhar.io.episode_log import EpisodeLogWriter
    from radhar.web.session import Catalogue

    logs, outside = tmp_path / "logs", tmp_path / "outside"
    logs.mkdir()
    outside.mkdir()
    for name in ("my drive.mcap", ".hidden.mcap", "fahrt-über.mcap", "UPPER.MCAP", "x.mcap"):
        with EpisodeLogWriter(logs / name, {"scenario": "corridor"}) as w:
            w.write_tick(_tick(0.0, 0.0))
    (outside / "secret.mcap").write_bytes((logs / "x.mcap").read_bytes())
    (logs / "link.mcap").symlink_to(outside / "secret.mcap")
    (logs / "up.mcap").symlink_to("../outside/secret.mcap")
    (logs / "dangling.mcap").symlink_to(tmp_path / "nothing")
    (logs / "folder.mcap").mkdir()
    (logs / "bench:fake.mcap").write_bytes(b"")
    (logs / "notes.txt").write_text("not a log")
    (logs / b"\xff-latin1.mcap".decode("utf-8", "surrogateescape")).write_bytes(b"")
    given = tmp_path / "x.mcap"
    given.write_bytes((logs / "x.mcap").read_bytes())
    cat = Catalogue(logs_dir=logs, replay=[given])
    names, refused = cat.logs()
    assert names == ["x.mcap", ".hidden.mcap", "UPPER.MCAP", "fahrt-über.mcap", "my drive.mcap"]
    reasons = {r["name"]: r["reason"] for r in refused}
    assert set(reasons) == {
        "link.mcap",
        "up.mcap",
        "dangling.mcap",
        "folder.mcap",
        "bench:fake.mcap",
        "x.mcap",
        "\\xff-latin1.mcap",
    }
    for name in ("link.mcap", "up.mcap", "dangling.mcap"):
        assert "symbolic link" in reasons[name]
        assert cat.log_path(name) is None and not cat.offers_log(name)
    assert reasons["folder.mcap"] == "not a regular file" and "benchmark" in reasons["bench:fake.mcap"]
    assert "--replay" in reasons["x.mcap"] and "UTF-8" in reasons["\\xff-latin1.mcap"]
    assert cat.log_path("x.mcap") == given
    assert cat.log_path("my drive.mcap") == logs / "my drive.mcap"
    for name in ("../outside/secret.mcap", "..", "", "/etc/passwd", "notes.txt", "folder.mcap", "a\0.mcap"):
        assert cat.log_path(name) is None, name
    assert cat.log_names() == names  # the benchmark rows would follow


def test_switching_scenario_while_recording_ends_the_recording_and_says_so(server: Server) -> None:
    from radhar.io.episode_log import EpisodeLog

    async def go() -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
        async with aiohttp.ClientSession() as s, s.ws_connect(server.url + "ws") as ws:
            await _until(ws, "map")
            await ws.send_json({"type": "record", "on": True})
            assert (await _until(ws, "recording"))["on"]
            await _drive(ws, 0.5, 0.5)
            await ws.send_json({"type": "scenario", "scenario": "doorway"})
            switched = await _collect(ws, lambda m: m["type"] == "map")
            await ws.send_json({"type": "record", "on": True})
            assert (await _until(ws, "recording"))["on"]
            await _states(ws, 5)
            await ws.send_json({"type": "reset"})
            reset = await _collect(ws, lambda m: m["type"] == "map")
            return switched, reset

    switched, reset = asyncio.run(go())
    for got, reason, scenario in (
        (switched, "the scenario was switched to doorway", "corridor"),
        (reset, "the episode was reset", "doorway"),
    ):
        kinds = [m["type"] for m in got]
        assert "logs" in kinds and "recording" in kinds, kinds
        rec = next(m for m in got if m["type"] == "recording")
        assert rec["on"] is False and rec["reason"] == reason and rec["ticks"] > 10
        logs = next(m for m in got if m["type"] == "logs")
        assert rec["file"] in logs["logs"]
        log = EpisodeLog.open(server.logs / rec["file"])  # closed cleanly: strict reading takes it
        assert len(log.ticks) == rec["ticks"] and log.meta["scenario"] == scenario


def test_a_recording_cut_by_sigkill_is_offered_and_replays_what_it_recovered(tmp_path: Path) -> None:
    """The server killed (SIGKILL) while a page records: the next server offers the cut
    log, replays the ticks that EpisodeLog.open(..., recover=True) recovers, and says so."""
    import signal

    from radhar.io.episode_log import EpisodeLog, EpisodeLogError

    logs = tmp_path / "logs"
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
    victim = Server(tmp_path / "a", logs=logs)
    try:

        async def record() -> Path:
            async with aiohttp.ClientSession() as s, s.ws_connect(victim.url + "ws") as ws:
                await _until(ws, "map")
                await ws.send_json({"type": "record", "on": True})
                path = logs / (await _until(ws, "recording"))["file"]
                end = time.monotonic() + 60
                while time.monotonic() < end:  # until a complete chunk (about 1 MB) is on disk
                    await _states(ws, 10)
                    try:
                        if len(EpisodeLog.open(path, recover=True).ticks) > 50:
                            break
                    except EpisodeLogError:
                        pass
                victim.proc.send_signal(signal.SIGKILL)  # still recording
                victim.proc.wait(10)
                return path

        path = asyncio.run(record())
    finally:
        victim.stop()
    with pytest.raises(EpisodeLogError, match="truncated"):
        EpisodeLog.open(path)
    kept = EpisodeLog.open(path, recover=True)
    assert kept.recovered is not None and len(kept.ticks) > 50

    server = Server(tmp_path / "b", logs=logs)
    try:

        async def replay() -> tuple[dict[str, Any], list[dict[str, Any]], list[dict[str, Any]]]:
            async with aiohttp.ClientSession() as s, s.ws_connect(server.url + "ws") as ws:
                hello = await _until(ws, "hello")
                await _until(ws, "map")
                await ws.send_json({"type": "replay", "log": path.name, "speed": 10.0})
                got = await _collect(ws, lambda m: m["type"] == "map")
                states = await _states(ws, 10)
                return hello, got, states

        hello, got, states = asyncio.run(replay())
        log = server.log()
    finally:
        server.stop()
    assert path.name in hello["logs"]
    m = got[-1]
    assert m["mode"] == "replay" and m["ticks"] == len(kept.ticks) and m["recovered"] == kept.recovered
    notice = next(n for n in got if n["type"] == "notice")
    assert notice["level"] == "warning" and f"replaying the {len(kept.ticks)} ticks" in notice["text"]
    assert "cut short" in notice["text"] and path.name in notice["text"]
    assert [s["mode"] for s in states] == ["replay"] * 10
    assert "Traceback" not in log


def test_the_page_says_what_it_cannot_replay_and_when_a_recording_ends(server: Server) -> None:
    """In the browser: a log in the folder that is not offered is listed with its reason;
    replaying an unreadable log and switching scenario while recording each leave a
    notice on the page, and the page stays connected."""
    sync_api, exe = _chromium()
    server.logs.mkdir(exist_ok=True)
    (server.logs / "unreadable.mcap").write_text("not an episode log")
    link = server.logs / "elsewhere.mcap"
    if not link.is_symlink():
        link.symlink_to("/etc/hostname")
    with sync_api.sync_playwright() as pw:
        browser = _launch(pw, exe)
        try:
            page = browser.new_context(viewport={"width": 1280, "height": 800}, bypass_csp=True).new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(server.url)
            page.wait_for_function("window.radhar && window.radhar.connected && window.radhar.state")
            refused = page.locator("#logs option.refused", has_text="elsewhere.mcap")
            assert refused.count() == 1 and refused.is_disabled()
            assert "not offered, a symbolic link" in refused.inner_text()
            assert page.locator("#notice").is_hidden()
            page.select_option("#logs", "unreadable.mcap")
            page.locator("#replay").click()
            page.wait_for_function("!document.getElementById('notice').hidden")
            text = page.locator("#notice").inner_text()
            assert "unreadable.mcap" in text and "not an MCAP file" in text, text
            assert page.get_attribute("#notice", "data-level") == "error"
            page.locator("#record").click()
            page.wait_for_function("window.radhar.state.recording === true")
            page.select_option("#scenario", "doorway")
            page.wait_for_function(
                "document.getElementById('notice').textContent.includes('recording ended')"
            )
            text = page.locator("#notice").inner_text()
            assert "the scenario was switched to doorway" in text and "ticks to drive-" in text, text
            page.wait_for_function(
                "window.radhar.state.scenario === 'doorway' && !window.radhar.state.recording"
            )
            assert page.locator("#record").inner_text() == "record"
            # The notice stays while states stream in (the status line changes 25 times a second).
            seen = page.evaluate("window.radhar.statesReceived")
            page.wait_for_function(f"window.radhar.statesReceived > {seen + 10}")
            assert "recording ended" in page.locator("#notice").inner_text()
            assert page.evaluate("window.radhar.connected") and not errors, errors
        finally:
            browser.close()
    assert server.alive() and "Traceback" not in server.log()


def test_the_policy_grammar_is_the_cores_and_the_page_builds_its_checkboxes_from_hello() -> None:
    # Issue 18: the grammar was written in Rust, in protocol.py, in the page and here.
    from radhar import _core

    assert protocol.POLICY_COMPONENTS == tuple(_core.POLICY_COMPONENTS)
    # What the core accepts, in the core's canonical order.
    assert protocol.check_policy("safety_limiter+haptic") == "haptic+safety_limiter"
    assert protocol.check_policy("none") == "none"
    for bad, why in (("haptic+haptic", "twice"), ("autopilot", "unknown"), ("", "short string")):
        with pytest.raises(protocol.MessageError, match=why):
            protocol.check_policy(bad)
    static = Path(protocol.__file__).parent / "static"
    page = (static / "index.html").read_text()
    assert 'type="checkbox"' not in page and 'id="policy"' in page
    assert "policy_components" in (static / "app.js").read_text()


# ------------------------------------------------------------------------- the chair


def _whill_scenario(folder: Path, time_limit: float = 60) -> Path:
    """The built-in corridor, for the WHILL Model CR (``chair: whill_model_cr``)."""
    from radhar import sim

    text = (sim.SCENARIO_DIR / "corridor.yaml").read_text().replace("name: corridor", "name: whill_corridor")
    assert "time_limit: 60\n" in text
    text = text.replace("time_limit: 60\n", f"time_limit: {time_limit}\n")
    path = folder / "whill_corridor.yaml"
    path.write_text(text + "chair: whill_model_cr\n")
    return path


def _outlines(name: str) -> tuple[list[Any], list[Any]]:
    """The preset's footprints (upright, arm out) as polygons of [x, y] lists."""
    from radhar import sim

    upright, arm = sim.chair_preset(name)["footprints"]
    return upright, arm


def test_the_map_message_carries_the_chair_the_episode_checks_its_paths_with(tmp_path: Path) -> None:
    # Issue 18: the page drew the default chair's outline whatever chair drove.
    from radhar import sim
    from radhar.io.episode_log import EpisodeLog
    from radhar.web.session import Catalogue, DriveSession, ReplaySession

    whill, default = _outlines("whill_model_cr"), _outlines("default")
    assert whill[0] != default[0]
    cat = Catalogue([_whill_scenario(tmp_path)], logs_dir=tmp_path / "drives")
    s = DriveSession(cat, "whill_corridor", "none", sim.default_table())
    chair = s.map_message()["chair"]
    assert chair["preset"] == "whill_model_cr" and chair["axle"] == [0.0, 0.0]
    assert chair["footprints"] == {"upright": whill[0], "arm_out_left": whill[1]}
    # They are the episode's own: those its collision table holds.
    assert [[p.tolist() for p in f.polygons] for f in s.ep.footprints] == list(whill)
    # The WHILL's drive axle is at the back: its box reaches 0.79 m ahead of it, 0.19 m behind.
    xs = [x for x, _ in chair["footprints"]["upright"][0]]
    assert (min(xs), max(xs)) == pytest.approx((-0.1925, 0.7925))
    s.set_scenario("corridor")
    chair = s.map_message()["chair"]
    assert chair["preset"] == "default" and chair["footprints"]["upright"] == default[0]
    # A drive recorded with the WHILL replays with the WHILL.
    s.set_scenario("whill_corridor")
    path = s.start_recording()
    for k in range(5):
        s.tick(0.01 * k)
    assert s.close_recording()
    meta = EpisodeLog.open(path).meta
    assert meta["chair_preset"] == "whill_model_cr" and meta["footprints"] == list(whill)
    r = ReplaySession.open(cat, path.name)
    assert r.map_message()["chair"]["footprints"]["upright"] == whill[0]
    # A log without footprints replays with its scenario's chair, else the default one.
    assert ReplaySession(cat, "x", [_tick(0.0, 0.0)], [], None, "whill_corridor").chair["preset"] == (
        "whill_model_cr"
    )
    bare = ReplaySession(cat, "x", [_tick(0.0, 0.0)], [], None, None)
    assert bare.map_message()["chair"]["footprints"]["upright"] == default[0]


def test_a_logged_episode_names_its_chair_for_a_replay(tmp_path: Path) -> None:
    from radhar import sim
    from radhar.io.episode_log import EpisodeLog

    log = tmp_path / "whill.mcap"
    sim.run_episode(_whill_scenario(tmp_path, time_limit=0.5), driver="expert", seed=0, log=log)
    meta = EpisodeLog.open(log).meta
    assert meta["chair_preset"] == "whill_model_cr"
    assert meta["footprints"] == list(_outlines("whill_model_cr"))


def test_the_page_draws_the_episodes_own_chair(tmp_path: Path) -> None:
    whill, default = _outlines("whill_model_cr"), _outlines("default")
    sync_api, exe = _chromium()
    s = Server(tmp_path, str(_whill_scenario(tmp_path)))
    try:
        with sync_api.sync_playwright() as pw:
            browser = _launch(pw, exe)
            try:
                errors: list[str] = []
                page = browser.new_context(
                    viewport={"width": 1024, "height": 700}, bypass_csp=True
                ).new_page()
                page.on("pageerror", lambda e: errors.append(str(e)))
                page.goto(s.url)
                page.wait_for_function("window.radhar && window.radhar.drawnChair", timeout=20000)
                drawn = page.evaluate("window.radhar.drawnChair")
                assert drawn["preset"] == "whill_model_cr" and drawn["polygons"] == whill[0], drawn
                assert (
                    drawn["axle"] == [0, 0] and page.get_attribute("body", "data-chair") == "whill_model_cr"
                )
                # Another scenario, another chair: the default one's outline.
                page.select_option("#scenario", "corridor")
                page.wait_for_function(
                    "window.radhar.drawnChair.preset === 'default' && window.radhar.map.scenario === 'corridor'"
                )
                drawn = page.evaluate("window.radhar.drawnChair")
                assert drawn["polygons"] == default[0], drawn
                assert not errors, errors
            finally:
                browser.close()
    finally:
        s.stop()
