"""One page's session: a drive (episode, plan filter, recording) or a replay.

A :class:`DriveSession` owns one :class:`radhar.Episode` stepped at its tick (100 Hz by
default) with the person's latest joystick deflection, a plan filter following that
signal (:class:`radhar.recognition.PlanFollower`: the posterior over the path set and
the recognised plan; under ``plan_assist`` the filter that acts on the chair), the
visual-guidance display the benchmark's simulated drivers read, and optionally an
episode log being written (MCAP, every tick with its plans, so that ``radhar learn``
can fit the person's own user model to it).

A :class:`ReplaySession` plays back a recorded episode log or a benchmark trajectory
against the wall clock. Both give the page the same ``state`` messages:

``t`` [s], ``pose``/``odom`` ``[x, y, theta]`` [m, m, rad] (world), ``velocity``,
``user_command``, ``command`` ``[v, omega]`` [m/s, rad/s], ``joystick`` ``[forward,
turn]`` in [-1, 1], ``force`` ``[forward, turn]`` [N] (haptic guidance; zero without
``haptic``), ``status``, ``posture``, ``people`` (rows ``[x, y, vx, vy]`` [m, m/s]),
``clearance`` [m], ``free`` (each path's collision-free time as a fraction of its
horizon, base64 of uint8, 255 = free to the horizon), ``posterior`` (each path's
probability relative to the most likely one, base64 of uint8), ``recognised`` (index
of the most likely path, -1 for none) and ``recognised_p``, ``reach`` (free reach [m]
per visual-guidance sector: sector s of n covers the bearings [-pi + s 2pi/n, -pi +
(s+1) 2pi/n) [rad], 0 straight ahead, positive to the left), ``scans``
(the scans taken since the last state: ``ranges`` base64 of uint16 [mm], 0 = no
return) and ``events`` since the last state, ``metrics`` (now and then).
"""

from __future__ import annotations

import base64
import bisect
import datetime as _dt
import json
import logging
import math
import os
import queue
import re
import stat
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import radhar
from radhar import recognition, sim
from radhar.io.limits import loads_json
from radhar.types import Event, Scan, StepRecord

__all__ = ["Catalogue", "DriveSession", "ReplaySession", "chair_message", "map_message"]

log = logging.getLogger("radhar.web")

#: Without a joystick message for this long the deflection falls back to zero [s].
JOYSTICK_TIMEOUT = 0.5
#: Metrics ride along with every this many state messages.
METRICS_EVERY = 5
#: Names of benchmark episodes offered for replay begin with this.
_BENCH_PREFIX = "bench:"


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def _fix(values: Any, digits: int = 4) -> list[float]:
    """A JSON-safe list of rounded floats (non-finite -> 0.0)."""
    out = []
    for v in np.asarray(values, dtype=np.float64).ravel():
        x = float(v)
        out.append(round(x, digits) if math.isfinite(x) else 0.0)
    return out


#: Non-finite free times read as the path's horizon (:func:`radhar.recognition.free_times`).
free_times = recognition.free_times


def free_fractions(free_time: Any, horizons: np.ndarray) -> str:
    """Collision-free times [s] as fractions of the horizons, base64 of uint8 (NaN = free)."""
    ft = np.asarray(free_time, dtype=np.float64)
    ft = np.where(np.isfinite(ft), ft, horizons)
    frac = np.clip(ft / np.maximum(horizons, 1e-9), 0.0, 1.0)
    return _b64(np.round(frac * 255.0).astype(np.uint8))


def relative_posterior(posterior: Any) -> tuple[str, int, float]:
    """(probabilities relative to the largest, base64 uint8; the most likely path; its probability)."""
    p = np.nan_to_num(np.asarray(posterior, dtype=np.float64), nan=0.0)
    if p.size == 0 or not p.max() > 0:
        return _b64(np.zeros(p.size, np.uint8)), -1, 0.0
    k = int(np.argmax(p))
    return _b64(np.round(p / p[k] * 255.0).astype(np.uint8)), k, float(p[k])


def scan_message(scan: Mapping[str, Any]) -> dict[str, Any]:
    """A scan for the page: ranges as base64 uint16 millimetres, 0 = no return."""
    r = np.asarray(scan["ranges"], dtype=np.float64)
    rmax = float(scan["range_max"])
    ok = np.isfinite(r) & (r > 0) & (r < rmax)
    mm = np.where(ok, np.round(np.where(ok, r, 0.0) * 1000.0), 0).astype("<u2")
    return {
        "name": str(scan["name"]),
        "mount": _fix(scan["mount"]),
        "angle_min": float(scan["angle_min"]),
        "angle_increment": float(scan["angle_increment"]),
        "range_max": rmax,
        "ranges": _b64(mm),
    }


#: Where the drive-axle midpoint lies in the robot frame [m]: its origin, the point
#: the pose follows (``radhar::geometry``'s frame; a footprint is placed around it).
AXLE = (0.0, 0.0)


def chair_message(footprints: Sequence[radhar.Footprint], preset: str | None) -> dict[str, Any]:
    """The ``chair`` of a ``map`` message: the chair that drives, as the episode checks
    its paths. ``preset`` is its name (None: a footprint of no preset), ``footprints``
    its outlines by posture (``upright``, ``arm_out_left``: polygons of ``[x, y]``
    vertices [m], robot frame; a chair of one footprint shows it in both) and ``axle``
    the drive-axle midpoint in that frame [m] (:data:`AXLE`)."""
    polys = [[p.tolist() for p in f.polygons] for f in footprints]
    if not polys:
        raise ValueError("a chair needs at least one footprint")
    return {
        "preset": preset,
        "footprints": {"upright": polys[0], "arm_out_left": polys[1] if len(polys) > 1 else polys[0]},
        "axle": list(AXLE),
    }


def preset_chair(name: str | None) -> dict[str, Any]:
    """:func:`chair_message` of the built-in chair `name` (None: the default chair)."""
    preset = sim.chair_preset(name or "default")
    return chair_message([radhar.Footprint(f) for f in preset["footprints"]], preset["name"])


def _logged_chair(meta: Mapping[str, Any], scenario: radhar.Scenario | None) -> dict[str, Any]:
    """The chair of a recorded episode: the footprints its log's meta holds
    (``footprints``, as :class:`DriveSession` and :func:`radhar.sim.run_episode` write
    them, with ``chair_preset``), else its scenario's preset, else the default chair."""
    fps = meta.get("footprints")
    if isinstance(fps, list) and fps:
        try:
            name = meta.get("chair_preset")
            return chair_message([radhar.Footprint(f) for f in fps], name if isinstance(name, str) else None)
        except (TypeError, ValueError) as e:  # GeometryError is a ValueError
            log.warning("the log's footprints are not valid (%s): drawing its scenario's chair", e)
    return preset_chair(scenario.chair if scenario is not None else None)


def map_message(world: radhar.World | None, scenario: radhar.Scenario | None, label: str) -> dict[str, Any]:
    """The ``map`` message: the world's occupancy bits (row 0 = lowest y, ``np.packbits``
    of the row-major (ny, nx) array, base64), resolution [m], extent [m], start and goals."""
    doc: dict[str, Any] = {"type": "map", "scenario": label, "occupancy": None}
    if world is not None:
        occ = np.asarray(world.occupancy, dtype=np.uint8)
        ny, nx = occ.shape
        doc.update(
            occupancy=_b64(np.packbits(occ.ravel() != 0)),
            shape=[int(ny), int(nx)],
            resolution=float(world.resolution),
            extent=_fix(world.extent),
        )
    if scenario is not None:
        d = scenario.to_dict()
        goals = []
        for k, g in enumerate(d.get("goals", [])):
            pose = g.get("pose", {})
            tol = g.get("tolerance", [0.3])
            goals.append(
                {
                    "name": str(g.get("name") or f"goal {k}"),
                    "pose": _fix([pose.get("x", 0.0), pose.get("y", 0.0), pose.get("theta", 0.0)]),
                    "tolerance": float(tol[0] if isinstance(tol, Sequence) else tol),
                }
            )
        doc.update(
            start=_fix(scenario.start), goals=goals, description=" ".join(scenario.description.split())
        )
    return doc


class Catalogue:
    """What a server offers: scenarios by name, episode logs and benchmark episodes by name.

    :param scenarios: extra scenario files (their stem becomes their name) besides the built-ins.
    :param logs_dir: the folder whose ``*.mcap`` files are offered (and where drives are recorded).
    :param replay: episode logs given on the command line, offered by file name.
    :param bench_dirs: benchmark result folders (``suite.json`` + ``trajectories.npz``).
    """

    def __init__(
        self,
        scenarios: Sequence[str | os.PathLike[str]] = (),
        logs_dir: str | os.PathLike[str] | None = None,
        replay: Sequence[str | os.PathLike[str]] = (),
        bench_dirs: Sequence[str | os.PathLike[str]] = (),
    ) -> None:
        self.scenario_files: dict[str, str] = {n: n for n in sim.scenario_names()}
        for s in scenarios:
            text = os.fspath(s)
            if text in self.scenario_files:
                continue
            sim.load_scenario(text)  # fails here, at start, on a bad file
            name = Path(text).stem
            while name in self.scenario_files:
                name += "_"
            self.scenario_files[name] = text
        self.logs_dir = None if logs_dir is None else Path(logs_dir)
        self.replay_files: dict[str, Path] = {}
        for r in replay:
            p = Path(r)
            if not p.is_file():
                raise FileNotFoundError(2, "No such episode log", os.fspath(p))
            self.replay_files[p.name] = p
        self.bench: dict[str, tuple[Path, dict[str, Any]]] = {}
        for d in bench_dirs:
            folder = Path(d)
            suite = folder / "suite.json"
            try:
                doc = loads_json(suite.read_text(encoding="utf-8"))
            except ValueError as e:  # malformed, too deep, not UTF-8
                raise ValueError(f"{suite}: not a benchmark's suite.json: {e}") from None
            rows = doc.get("rows", []) if isinstance(doc, dict) else None
            if not (folder / "trajectories.npz").is_file():
                raise FileNotFoundError(2, "No trajectories.npz", os.fspath(folder))
            for row in rows if isinstance(rows, list) else []:
                key = row.get("key") if isinstance(row, dict) else None
                if isinstance(key, str):
                    self.bench[f"{_BENCH_PREFIX}{key}"] = (folder, row)
        self._worlds: dict[str, tuple[radhar.Scenario, radhar.World]] = {}

    def scenario_names(self) -> list[str]:
        """The scenario names a page may ask for."""
        return list(self.scenario_files)

    def scenario(self, name: str) -> tuple[radhar.Scenario, radhar.World]:
        """The scenario and its rasterised world (built once per name)."""
        if name not in self._worlds:
            scen = sim.load_scenario(self.scenario_files[name])
            self._worlds[name] = (scen, radhar.World(scen, 0.02))
        return self._worlds[name]

    def log_names(self) -> list[str]:
        """The episode names a page may replay: recorded drives, logs and benchmark rows."""
        return self.logs()[0]

    def logs(self) -> tuple[list[str], list[dict[str, str]]]:
        """(:meth:`log_names`, the ``.mcap`` files of the logs folder not offered, each
        ``{"name", "reason"}``): every log in the folder is one or the other."""
        names = list(self.replay_files)
        refused: list[dict[str, str]] = []
        if self.logs_dir is not None:
            try:
                entries = sorted(os.scandir(self.logs_dir), key=lambda e: e.name)
            except FileNotFoundError:
                entries = []  # made by the first recording
            except OSError as e:
                entries = []
                refused.append(
                    {"name": str(self.logs_dir), "reason": f"cannot list the folder: {e.strerror}"}
                )
            for entry in entries:
                if not entry.name.lower().endswith(".mcap"):
                    continue  # not an episode log
                reason = self._refusal(entry.name, entry)
                if reason is None:
                    names.append(entry.name)
                else:
                    refused.append({"name": _printable(entry.name), "reason": reason})
        return names + list(self.bench), refused

    def _refusal(self, name: str, entry: os.DirEntry[str] | None = None) -> str | None:
        """Why the logs folder's file `name` is not offered, or None when it is."""
        try:
            name.encode("utf-8")
        except UnicodeEncodeError:
            return "its name is not UTF-8 (rename it)"
        if name in self.replay_files:
            return "a --replay file of the same name is offered instead"
        if name.startswith(_BENCH_PREFIX):
            return f"a name starting with {_BENCH_PREFIX!r} reads as a benchmark episode's (rename it)"
        link = "a symbolic link: the page replays only files inside the logs folder"
        try:
            if entry is not None:
                if entry.is_symlink():
                    return link
                regular = entry.is_file(follow_symlinks=False)
            elif self.logs_dir is None:
                return "no logs folder (--logs DIR)"
            else:
                mode = os.lstat(self.logs_dir / name).st_mode
                if stat.S_ISLNK(mode):
                    return link
                regular = stat.S_ISREG(mode)
        except OSError as e:
            return f"cannot be read: {e.strerror}"
        return None if regular else "not a regular file"

    def offers_log(self, name: str) -> bool:
        """Whether `name` is one of :meth:`log_names` (without listing the folder)."""
        return name in self.bench or self.log_path(name) is not None

    def log_path(self, name: str) -> Path | None:
        """The file of a log name offered by :meth:`log_names` (None for others): a
        ``--replay`` file, or a regular file right inside the logs folder, never a link."""
        if name in self.replay_files:
            return self.replay_files[name]
        if (
            self.logs_dir is None
            or name in ("", ".", "..")
            or "/" in name
            or "\0" in name
            or not name.lower().endswith(".mcap")
        ):
            return None
        return None if self._refusal(name) is not None else self.logs_dir / name


def _printable(name: str) -> str:
    """A file name as the page can show it (undecodable bytes as \\xNN)."""
    return name.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


class _Recorder:
    """An episode log written by a thread of its own, so that the checks and the
    compression of every tick (a few ms each) do not hold up the real-time loop."""

    def __init__(self, writer: Any, path: Path) -> None:
        self.writer = writer
        self.path = path
        self.queue: queue.Queue[tuple[dict[str, Any], list[dict[str, Any]]] | None] = queue.Queue()
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._work, name=f"radhar-record-{path.name}", daemon=True)
        self.thread.start()

    def put(self, tick: dict[str, Any], events: list[dict[str, Any]]) -> None:
        """Queues one tick record (without ``events``) and its events."""
        if self.error is None:
            self.queue.put((tick, events))

    def _work(self) -> None:
        while True:
            item = self.queue.get()
            if item is None:
                break
            if self.error is not None:
                continue
            tick, events = item
            try:
                self.writer.write_tick(tick)
                for e in events:
                    self.writer.write_event(e)
            except (ValueError, OSError) as e:
                self.error = e
                log.error("recording to %s stopped: %s", self.path, e)

    def close(self) -> None:
        """Writes what is queued, closes the file; raises what went wrong while writing."""
        self.queue.put(None)
        self.thread.join()
        self.writer.close()
        if self.error is not None:
            raise OSError(f"{self.path}: recording failed: {self.error}") from self.error


class DriveSession:
    """A person driving one episode: the latest joystick, the filter, the recording.

    :param catalogue: where scenarios come from and recordings go.
    :param scenario: a name of ``catalogue.scenario_names()``.
    :param policy: the shared-control policy (already checked).
    :param table: the collision table shared by every session.
    :param seed: seed of the episode's random sources.
    """

    mode = "drive"

    def __init__(
        self,
        catalogue: Catalogue,
        scenario: str,
        policy: str,
        table: radhar.CollisionTable,
        *,
        seed: int = 0,
        session_id: str = "0",
    ) -> None:
        self.catalogue = catalogue
        self.table = table
        self.seed = int(seed)
        self.session_id = session_id
        self.paths = table.paths
        self.horizons = np.asarray(table.paths.array, dtype=np.float64)[:, 2].copy()
        self.scenario_name = scenario
        self.policy = policy
        self.writer: Any = None
        self.record_path: Path | None = None
        self.recorded_ticks = 0
        #: Messages for the page that the session itself has to say (a recording ended).
        self.outbox: list[dict[str, Any]] = []
        self._new_episode()

    # ------------------------------------------------------------------ episode

    def _new_episode(self) -> None:
        self.close_recording("a new episode began")
        scen, world = self.catalogue.scenario(self.scenario_name)
        self.scen, self.world = scen, world
        # A scenario meant for another chair drives with that chair's table.
        table = self.table if scen.chair in (None, "default") else None
        self.ep = sim.make_episode(
            scen, seed=self.seed, config={"policy": self.policy}, table=table, world=world
        )
        cfg = json.loads(self.ep.config())
        self.config = cfg
        # The chair the page draws: the footprints this episode checks its paths with.
        self.chair = chair_message(self.ep.footprints, scen.chair or "default")
        self.dt = 1.0 / float(cfg["tick_hz"])
        self.sectors = int(cfg.get("screen", {}).get("sectors", 72))
        # Under plan_assist the page shows the filter that acts, else the default one.
        self.follower = recognition.PlanFollower(self.paths, keep=False)
        self.joystick = (0.0, 0.0)
        self.joystick_wall: float | None = None
        self.record: StepRecord | None = None
        self.posterior: np.ndarray | None = None
        self.scans: list[Scan] = []
        self.events: list[Event] = []
        self.pushes = 0
        self.map_sent = False

    def set_scenario(self, name: str) -> None:
        """A new episode of scenario `name` (checked against the catalogue by the caller)."""
        self.scenario_name = name
        self._new_episode()

    def reset(self) -> None:
        """The same scenario and policy again from the start."""
        self._new_episode()

    def set_policy(self, policy: str) -> None:
        """Switches the policy from the next tick on (the name is already checked)."""
        self.ep.set_policy(policy)
        self.policy = policy

    def set_joystick(self, forward: float, turn: float, wall: float) -> None:
        """The person's deflection in [-1, 1] (checked), received at wall time `wall` [s]."""
        self.joystick = (float(forward), float(turn))
        self.joystick_wall = wall

    @property
    def running(self) -> bool:
        return self.record is None or self.record["status"] == "running"

    def tick(self, wall: float) -> None:
        """Steps the episode one tick with the latest deflection (zero once it is older than
        :data:`JOYSTICK_TIMEOUT`); updates the filter and writes the recording."""
        if not self.running:
            return
        if self.joystick_wall is None or wall - self.joystick_wall > JOYSTICK_TIMEOUT:
            self.joystick = (0.0, 0.0)
        rec = self.ep.step(joystick=self.joystick, plans=True)
        self.record = rec
        self.posterior = self.follower.follow(self.ep, rec, self.dt)
        if "scans" in rec:
            self.scans.extend(rec["scans"])
            del self.scans[:-12]
        self.events.extend(rec["events"])
        if self.writer is not None:
            self.writer.put({k: v for k, v in rec.items() if k != "events"}, rec["events"])
            self.recorded_ticks += 1
        if rec["status"] != "running":
            log.info("session %s: episode %s at t = %.2f s", self.session_id, rec["status"], rec["t"])
            try:
                self.close_recording(f"the episode ended ({rec['status']} at t = {rec['t']:.2f} s)")
            except OSError as e:
                log.error("session %s: %s", self.session_id, e)
                self.outbox.append({"type": "notice", "level": "error", "text": f"record: {e}"[:500]})

    # ---------------------------------------------------------------- recording

    def start_recording(self) -> Path:
        """Starts writing the drive from the next tick to a new log in the catalogue's folder."""
        if self.writer is not None:
            assert self.record_path is not None
            return self.record_path
        from radhar.io.episode_log import EpisodeLogWriter

        folder = self.catalogue.logs_dir
        if folder is None:
            raise OSError("recording needs a folder for the logs (--logs DIR)")
        folder.mkdir(parents=True, exist_ok=True)
        stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S")
        base = re.sub(r"[^A-Za-z0-9_-]", "_", self.scen.name)[:40] or "drive"
        path = folder / f"drive-{base}-{stamp}-{self.session_id}.mcap"
        k = 1
        while path.exists():
            path = folder / f"drive-{base}-{stamp}-{self.session_id}-{k}.mcap"
            k += 1
        meta = {
            "scenario": self.scen.name,
            "scenario_file": self.catalogue.scenario_files[self.scenario_name],
            "seed": self.seed,
            "tick_hz": float(self.config["tick_hz"]),
            "radhar_version": radhar.__version__,
            "driver": {"kind": "person", "source": "radhar drive"},
            "policy": self.policy,
            "paths": self.paths.array.tolist(),
            "chair": self.config["chair"],
            "chair_preset": self.chair["preset"],
            "footprints": [[p.tolist() for p in f.polygons] for f in self.ep.footprints],
        }
        self.writer = _Recorder(EpisodeLogWriter(path, meta), path)
        self.record_path = path
        self.recorded_ticks = 0
        log.info("session %s: recording to %s", self.session_id, path)
        return path

    def close_recording(self, reason: str | None = None) -> bool:
        """Closes the log being written, if any (after writing every tick queued), and
        queues for the page the updated log list and a ``recording`` message saying so.

        :param reason: why the recording ended when the person did not stop it (a new
            scenario, a replay, the episode's end); None when they did.
        :returns: whether a recording was open.
        :raises OSError: the log could not be written (a full disk, ...); the recording
            is over all the same.
        """
        if self.writer is None:
            return False
        writer, self.writer = self.writer, None
        try:
            writer.close()
        finally:
            log.info(
                "session %s: wrote %d ticks to %s (%s)",
                self.session_id,
                self.recorded_ticks,
                self.record_path,
                reason or "stopped on the page",
            )
            names, refused = self.catalogue.logs()
            self.outbox.append({"type": "logs", "logs": names, "logs_refused": refused})
            self.outbox.append(self.recording_message(reason))
        return True

    def recording_message(self, reason: str | None = None) -> dict[str, Any]:
        """The ``recording`` message: ``on``, ``file`` (the latest recording's name),
        ``ticks`` written to it, and ``reason`` it ended when not by the person (or None)."""
        return {
            "type": "recording",
            "on": self.writer is not None,
            "file": None if self.record_path is None else self.record_path.name,
            "ticks": self.recorded_ticks,
            "reason": reason,
        }

    def close(self, reason: str = "the page closed") -> None:
        """Ends the session: a recording in progress is closed, for `reason`."""
        self.close_recording(reason)

    # ------------------------------------------------------------------ messages

    def map_message(self) -> dict[str, Any]:
        doc = map_message(self.world, self.scen, self.scenario_name)
        doc.update(mode="drive", policy=self.policy, sectors=self.sectors, chair=self.chair)
        return doc

    def state(self) -> dict[str, Any] | None:
        """The ``state`` message of the last tick (None before the first)."""
        rec = self.record
        if rec is None:
            return None
        plans = np.asarray(rec["plans"], dtype=np.float32)
        post, best, best_p = relative_posterior(self.posterior if self.posterior is not None else [])
        reach = radhar.visual_guidance(self.paths, free_times(plans, self.horizons), self.sectors)
        doc: dict[str, Any] = {
            "type": "state",
            "mode": "drive",
            "scenario": self.scenario_name,
            "policy": self.policy,
            "t": float(rec["t"]),
            "status": rec["status"],
            "posture": rec["posture"],
            "free": free_fractions(plans, self.horizons),
            "posterior": post,
            "recognised": best,
            "recognised_p": round(best_p, 4),
            "reach": _fix(reach, 3),
            "scans": [scan_message(s) for s in self.scans],
            "events": [_event(e) for e in self.events],
            "people": [_fix(p, 3) for p in rec["people"]],
            "clearance": _fix([rec.get("clearance", 0.0)])[0],
            "recording": self.writer is not None,
        }
        for key in ("pose", "odom", "velocity", "joystick", "user_command", "command"):
            doc[key] = _fix(rec[key])
        doc["force"] = _fix(rec.get("force") or [0.0, 0.0])
        self.scans, self.events = [], []
        if self.pushes % METRICS_EVERY == 0 or rec["status"] != "running":
            doc["metrics"] = _metrics(self.ep.metrics())
        self.pushes += 1
        return doc


def _event(e: Mapping[str, Any]) -> dict[str, Any]:
    return {
        "t": _fix([e.get("t", 0.0)])[0],
        "kind": str(e.get("kind", "")),
        "detail": str(e.get("detail", ""))[:200],
    }


def _metrics(m: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in m.items():
        if isinstance(v, bool) or v is None or isinstance(v, (str, int)):
            out[k] = v
        elif isinstance(v, float):
            out[k] = round(v, 4) if math.isfinite(v) else None
    return out


class ReplaySession:
    """A recorded episode log or a benchmark trajectory played against the wall clock.

    :param name: the name the catalogue offered.
    :param ticks: tick dicts in time order (at least ``t`` and ``pose``).
    :param events: event dicts in time order.
    :param paths: the path set's rows ``[v, omega, horizon]`` when the ticks have plans.
    :param scenario: the catalogue's name of the scenario driven, when known (for the map).
    """

    mode = "replay"

    def __init__(
        self,
        catalogue: Catalogue,
        name: str,
        ticks: list[dict[str, Any]],
        events: list[dict[str, Any]],
        paths: np.ndarray | None,
        scenario: str | None,
        *,
        sectors: int = 72,
        speed: float = 1.0,
        chair: dict[str, Any] | None = None,
    ) -> None:
        if not ticks:
            raise ValueError(f"{name}: no ticks to replay")
        self.catalogue = catalogue
        self.name = name
        self.ticks = ticks
        self.events = events
        self.times = [float(t["t"]) for t in ticks]
        self.paths = (
            None if paths is None or len(paths) == 0 else radhar.PathSet(np.asarray(paths, np.float64))
        )
        self.horizons = None if paths is None else np.asarray(paths, dtype=np.float64)[:, 2]
        self.scenario_name = scenario
        #: The chair the page draws (:func:`chair_message`); by default the scenario's.
        self.chair = chair or preset_chair(catalogue.scenario(scenario)[0].chair if scenario else None)
        self.sectors = sectors
        self.speed = float(speed)
        self.playing = True
        self.position = self.times[0]  # simulated time [s]
        self.index = -1  # last tick sent
        self.event_index = 0
        self.pushes = 0
        self.map_sent = False
        self.running = True
        #: What a cut log gave (see :meth:`radhar.io.episode_log.EpisodeLog.open`), or None.
        self.recovered: dict[str, Any] | None = None
        self.outbox: list[dict[str, Any]] = []

    @classmethod
    def open(cls, catalogue: Catalogue, name: str, *, speed: float = 1.0) -> ReplaySession:
        """The replay of a name from ``catalogue.log_names()``; a recording cut short
        (its writer killed) replays what its complete chunks hold, and ``recovered`` and
        a warning notice in :attr:`outbox` say how much that is.

        :raises EpisodeLogError: the log cannot be read (or nothing of it can be
            recovered). :raises ValueError: nothing to replay.
        """
        if name in catalogue.bench:
            folder, row = catalogue.bench[name]
            with np.load(folder / "trajectories.npz") as z:
                array = row["key"].replace("/", "__")
                if array not in z.files:
                    raise ValueError(f"{folder / 'trajectories.npz'}: no trajectory of {row['key']}")
                traj = np.asarray(z[array], dtype=np.float64).reshape(-1, 4)
            ticks = [{"t": float(r[0]), "pose": [float(r[1]), float(r[2]), float(r[3])]} for r in traj]
            scen = row.get("scenario")
            label = scen if isinstance(scen, str) and scen in catalogue.scenario_files else None
            return cls(catalogue, name, ticks, [], None, label, speed=speed)
        from radhar.io.episode_log import EpisodeLog

        path = catalogue.log_path(name)
        if path is None:
            raise ValueError(f"{name}: not an offered episode log")
        ep_log = EpisodeLog.open(path, recover=True)
        scen = ep_log.meta.get("scenario")
        label = scen if isinstance(scen, str) and scen in catalogue.scenario_files else None
        paths = ep_log.meta.get("paths")
        arr = None if paths is None else np.asarray(paths, dtype=np.float64).reshape(-1, 3)
        chair = _logged_chair(ep_log.meta, catalogue.scenario(label)[0] if label is not None else None)
        replay = cls(catalogue, name, ep_log.ticks, ep_log.events, arr, label, speed=speed, chair=chair)
        r = ep_log.recovered
        if r is not None:
            replay.recovered = r
            seconds = replay.times[-1] - replay.times[0]
            replay.outbox.append(
                {
                    "type": "notice",
                    "level": "warning",
                    "text": f"{name} was cut short: replaying the {len(replay.ticks)} ticks "
                    f"({seconds:.1f} s) recovered from its complete chunks ({r['messages']} messages "
                    f"of a {r['bytes']}-byte file); the rest is lost ({r['reason']})"[:500],
                }
            )
        return replay

    def control(self, action: str, speed: float | None) -> None:
        """``play``, ``pause`` or ``restart``; a new speed [times real time] when given."""
        if speed is not None:
            self.speed = speed
        if action == "pause":
            self.playing = False
        elif action == "play":
            if self.index >= len(self.ticks) - 1:
                self.restart()
            self.playing = True
        else:
            self.restart()

    def restart(self) -> None:
        self.position = self.times[0]
        self.index = -1
        self.event_index = 0
        self.playing = True

    def advance(self, seconds: float) -> None:
        """Moves the replay clock by `seconds` of wall time [s] (times the speed)."""
        if self.playing:
            self.position = min(self.position + seconds * self.speed, self.times[-1])
            if self.position >= self.times[-1]:
                self.playing = False

    def map_message(self) -> dict[str, Any]:
        if self.scenario_name is not None:
            scen, world = self.catalogue.scenario(self.scenario_name)
            doc = map_message(world, scen, self.scenario_name)
        else:
            doc = map_message(None, None, "")
        doc.update(
            mode="replay",
            chair=self.chair,
            log=self.name,
            ticks=len(self.ticks),
            duration=self.times[-1] - self.times[0],
            recovered=self.recovered,
        )
        doc["sectors"] = self.sectors
        return doc

    def close(self, reason: str = "") -> None:
        pass

    def state(self) -> dict[str, Any] | None:
        """The ``state`` message at the replay clock."""
        k = max(bisect.bisect_right(self.times, self.position) - 1, 0)
        previous, self.index = self.index, k
        tick = self.ticks[k]
        doc: dict[str, Any] = {
            "type": "state",
            "mode": "replay",
            "log": self.name,
            "t": float(tick["t"]),
            "progress": round((k + 1) / len(self.ticks), 4),
            "playing": self.playing,
            "speed": self.speed,
            "status": str(tick.get("status", "replay")),
            "posture": str(tick.get("posture", "upright")),
            "people": [_fix(p, 3) for p in tick.get("people", [])],
            "clearance": _fix([tick.get("clearance") or 0.0])[0],
            "recording": False,
        }
        for key, n in (("pose", 3), ("odom", 3), ("velocity", 2), ("joystick", 2), ("user_command", 2)):
            value = tick.get(key)
            if value is None and key == "odom":
                value = tick["pose"]
            doc[key] = _fix(value if value is not None else [0.0] * n)
        doc["command"] = _fix(tick.get("command") or [0.0, 0.0])
        doc["force"] = _fix(tick.get("force") or [0.0, 0.0])
        # The last plans and posterior at or before this tick (a log has them every few ticks).
        if self.paths is not None and self.horizons is not None:
            for j in range(k, max(k - 50, -1), -1):
                plans = self.ticks[j].get("plans")
                if plans is not None:
                    ft = np.asarray(plans, dtype=np.float32)
                    if ft.shape == self.horizons.shape:
                        doc["free"] = free_fractions(ft, self.horizons)
                        reach = radhar.visual_guidance(
                            self.paths, free_times(ft, self.horizons), self.sectors
                        )
                        doc["reach"] = _fix(reach, 3)
                        post = self.ticks[j].get("posterior")
                        if post is not None and len(post) == len(ft):
                            doc["posterior"], doc["recognised"], p = relative_posterior(post)
                            doc["recognised_p"] = round(p, 4)
                    break
        lo = previous + 1 if previous < k else k
        scans: list[dict[str, Any]] = []
        for j in range(lo, k + 1):
            scans.extend(self.ticks[j].get("scans") or [])
        doc["scans"] = [scan_message(s) for s in scans[-12:]]
        if previous > k:
            self.event_index = 0
        events = []
        while self.event_index < len(self.events) and self.events[self.event_index]["t"] <= doc["t"]:
            events.append(_event(self.events[self.event_index]))
            self.event_index += 1
        doc["events"] = events[-20:]
        self.pushes += 1
        return doc
