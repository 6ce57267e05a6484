"""radhar sim: the browser simulator's server, its message checks, recording and replay,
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

aiohttp = pytest.importorskip("aiohttp", reason="radhar sim needs aiohttp (requirements-dev.txt)")

from radhar.web import add_cli, protocol

START_TIMEOUT = 60.0  # [s]: interpreter, the collision table (about 2 s), the port


class Server:
    """``python -m radhar.web`` in a subprocess on a free port; its log goes to a file."""

    def __init__(self, folder: Path, *extra: str) -> None:
        self.logs = folder / "logs"
        self.stderr_path = folder / "server.log"
        self._stderr = open(self.stderr_path, "w")  # noqa: SIM115 - open while the server runs
        args = [
            sys.executable,
            "-m",
            "radhar.web",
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
            raise AssertionError(f"radhar sim did not start: {line!r}\n{self.log()}")
        self.url = line[0].split("serving ", 1)[1].split()[0]
        parts = urlsplit(self.url)
        self.host, self.port = parts.hostname or "127.0.0.1", parts.port or 80

    def log(self) -> str:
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


def test_the_sim_command_parses_its_options() -> None:
    parser = argparse.ArgumentParser(prog="radhar")
    add_cli(parser.add_subparsers())
    args = parser.parse_args(
        ["sim", "doorway", "--no-browser", "--port", "0", "--policy", "visual+safety_limiter"]
    )
    assert (args.scenario, args.port, args.no_browser, args.policy) == (
        "doorway",
        0,
        True,
        "visual+safety_limiter",
    )
    assert args.host == "127.0.0.1" and callable(args.handler)
    for bad in (["sim", "--policy", "autopilot"], ["sim", "--port", "70000"]):
        with pytest.raises(SystemExit):
            parser.parse_args(bad)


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
        line for line in log.splitlines() if line.startswith(f"radhar sim: WARNING page {sid[0]}: dropped")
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
        browser = pw.chromium.launch(
            executable_path=exe,
            headless=True,
            args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"],
        )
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
            shot = Path(os.environ.get("RADHAR_SCREENSHOT", tmp_path / "radhar-sim.png"))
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
