"""Peer benchmark: radhar's collision query against MRPT's look-up-table PTG.

MRPT's ``mrpt::nav::CPTG_DiffDrive_C`` (a ``CPTG_DiffDrive_CollisionGridBased``) keeps,
like radhar's ``CollisionTable``, a precomputed grid that lists for every cell the
paths that sweep it and how far along.  The C++ harness ``radhar-mrpt-peer`` (sources
in ``bench/peers/mrpt`` of the radhar repository) builds that PTG for a footprint,
caches MRPT's grid on disk, and times MRPT's own query (``initTPObstacles`` then
``updateTPObstacle`` for every obstacle point) on given scenes.  This module finds
MRPT, builds the harness with CMake and runs it.

Only the standard library is used, so the module imports on machines without MRPT;
:func:`mrpt_available` says whether the peer can run there.

Where the C++ sources are
-------------------------
The Python package may be installed into a virtual environment, away from the
repository, while the C++ sources stay in the repository.  :func:`peer_source_dir`
therefore looks, in this order, at

1. an explicit ``source_dir`` argument (the ``bench/peers/mrpt`` folder itself),
2. the environment variable ``RADHAR_ROOT`` (the repository root), giving
   ``$RADHAR_ROOT/bench/peers/mrpt``,
3. as a fallback, the repository this file sits in when it is used from a checkout:
   ``Path(__file__).resolve().parents[5] / "bench/peers/mrpt"`` (this file is
   ``<root>/bindings/python/python/radhar/bench/mrpt.py``),

and checks that the folder holds ``CMakeLists.txt``; otherwise it raises
:class:`MrptPeerError` saying to set ``RADHAR_ROOT``.

Example::

    from pathlib import Path
    from radhar.bench.mrpt import mrpt_available, run_mrpt

    ok, why = mrpt_available()
    if ok:
        result = run_mrpt(Path("footprint.json"), {"corridor": Path("corridor.csv")},
                          paths=1000, resolution=0.02, cache_dir=Path(".cache/mrpt"))
        print(result["scenes"][0]["query_us"]["median"])
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

__all__ = [
    "PEER_BINARY",
    "MrptPeerError",
    "build_peer",
    "default_build_dir",
    "mrpt_available",
    "peer_source_dir",
    "run_mrpt",
]

#: Name of the harness executable in the build folder.
PEER_BINARY = "radhar-mrpt-peer"

_INSTALL_HINT = "apt-get install libmrpt-nav-dev"
_SOURCES = ("CMakeLists.txt", "mrpt_peer.cpp")
_TAIL_LINES = 40


class MrptPeerError(RuntimeError):
    """The MRPT peer could not be found, built or run; the message says why."""


def _tail(text: str, lines: int = _TAIL_LINES) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])


def _prefixes() -> list[Path]:
    """Install prefixes where MRPT may live: CMAKE_PREFIX_PATH, then the usual ones."""
    entries = os.environ.get("CMAKE_PREFIX_PATH", "").split(os.pathsep)
    out = [Path(entry) for entry in entries if entry]
    return [*out, Path("/usr"), Path("/usr/local"), Path("/opt/mrpt")]


def _find_version_header() -> Path | None:
    for prefix in _prefixes():
        header = prefix / "include" / "mrpt" / "version.h"
        if header.is_file():
            return header
    return None


def _find_nav_cmake_config() -> Path | None:
    for prefix in _prefixes():
        for pattern in (
            "lib/*/cmake/mrpt-nav/mrpt-nav-config.cmake",
            "lib/cmake/mrpt-nav/mrpt-nav-config.cmake",
            "share/mrpt-nav/mrpt-nav-config.cmake",
        ):
            for hit in sorted(prefix.glob(pattern)):
                return hit
    return None


def _dpkg_version(package: str) -> str | None:
    dpkg_query = shutil.which("dpkg-query")
    if dpkg_query is None:
        return None
    try:
        proc = subprocess.run(
            [dpkg_query, "-W", "-f=${Status}\t${Version}", package],
            capture_output=True,
            text=True,
            timeout=30,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if proc.returncode != 0 or "\t" not in proc.stdout:
        return None
    status, version = proc.stdout.split("\t", 1)
    return version.strip() if status.endswith(" installed") else None


def mrpt_available() -> tuple[bool, str]:
    """Whether the MRPT peer can be built here.

    Returns ``(True, version)`` with MRPT's version (e.g. ``"2.5.8"``, read from
    ``mrpt/version.h``), or ``(False, why)`` naming what is missing: MRPT's
    navigation library and headers (Debian/Ubuntu: ``libmrpt-nav-dev``), ``cmake``
    or a C++ compiler.
    """
    header = _find_version_header()
    config = _find_nav_cmake_config()
    if header is None or config is None:
        dpkg = _dpkg_version("libmrpt-nav-dev")
        if dpkg is None:
            return False, f"libmrpt-nav-dev is not installed ({_INSTALL_HINT})"
        what = "mrpt/version.h" if header is None else "the mrpt-nav CMake config"
        return False, (
            f"libmrpt-nav-dev {dpkg} is installed but {what} was not found; "
            "set CMAKE_PREFIX_PATH to MRPT's install prefix"
        )
    match = re.search(
        r'MRPT_version_str\[\]\s*=\s*"MRPT\s+([^"]+)"',
        header.read_text(errors="replace"),
    )
    version = match.group(1).strip() if match else (_dpkg_version("libmrpt-nav-dev") or "unknown")
    if shutil.which("cmake") is None:
        return (
            False,
            f"MRPT {version} is installed but cmake is not (apt-get install cmake)",
        )
    compilers = [os.environ.get("CXX", ""), "c++", "g++", "clang++"]
    if not any(c and shutil.which(c) for c in compilers):
        return (
            False,
            f"MRPT {version} is installed but no C++ compiler is (apt-get install g++)",
        )
    return True, version


def peer_source_dir(source_dir: Path | None = None) -> Path:
    """The folder ``bench/peers/mrpt`` with the harness's C++ sources.

    Order: ``source_dir`` if given; ``$RADHAR_ROOT/bench/peers/mrpt`` if the
    environment variable ``RADHAR_ROOT`` (the repository root) is set; else the
    repository this file sits in, ``Path(__file__).resolve().parents[5] /
    "bench/peers/mrpt"``.  Raises :class:`MrptPeerError` when the folder has no
    ``CMakeLists.txt``.
    """
    if source_dir is not None:
        candidate, origin = Path(source_dir), "the source_dir argument"
    elif os.environ.get("RADHAR_ROOT"):
        candidate = Path(os.environ["RADHAR_ROOT"]) / "bench" / "peers" / "mrpt"
        origin = "RADHAR_ROOT"
    else:
        candidate = Path(__file__).resolve().parents[5] / "bench" / "peers" / "mrpt"
        origin = "the location of radhar/bench/mrpt.py"
    if not (candidate / "CMakeLists.txt").is_file():
        raise MrptPeerError(
            f"{candidate} (from {origin}) holds no CMakeLists.txt of the MRPT peer; "
            "set RADHAR_ROOT to the radhar repository root"
        )
    return candidate.resolve()


def default_build_dir(source_dir: Path | None = None) -> Path:
    """``<repository root>/.cache/mrpt-peer/build`` (git-ignored) for the sources."""
    return peer_source_dir(source_dir).parents[2] / ".cache" / "mrpt-peer" / "build"


def _configured_source(cache_file: Path) -> Path | None:
    try:
        text = cache_file.read_text(errors="replace")
    except OSError:
        return None
    match = re.search(r"^CMAKE_HOME_DIRECTORY:INTERNAL=(.*)$", text, flags=re.MULTILINE)
    return Path(match.group(1).strip()).resolve() if match else None


def _run_cmake(args: list[str], what: str, timeout_s: float) -> None:
    try:
        proc = subprocess.run(
            args,
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=False,
        )
    except subprocess.TimeoutExpired as e:
        raw = e.stdout or b""
        out = raw.decode(errors="replace") if isinstance(raw, bytes) else raw
        raise MrptPeerError(
            f"{what} timed out after {timeout_s:.0f} s: {' '.join(args)}\n{_tail(out)}"
        ) from e
    except OSError as e:
        raise MrptPeerError(f"{what} could not start ({' '.join(args)}): {e}") from e
    if proc.returncode != 0:
        raise MrptPeerError(
            f"{what} failed (exit {proc.returncode}): {' '.join(args)}\n{_tail(proc.stdout + proc.stderr)}"
        )


def build_peer(
    build_dir: Path,
    source_dir: Path | None = None,
    jobs: int = 1,
    timeout_s: float = 900,
) -> Path:
    """Configures and builds ``radhar-mrpt-peer`` (Release, -O2) in ``build_dir``.

    Skips the build when the binary is newer than ``CMakeLists.txt`` and
    ``mrpt_peer.cpp``.  ``jobs`` is passed to ``cmake --build -j``.  Returns the
    binary's path.  Raises :class:`MrptPeerError` (a ``RuntimeError``) with the tail of
    CMake's output when MRPT is missing or configuring/compiling fails.
    """
    src = peer_source_dir(source_dir)
    build = Path(build_dir).resolve()
    binary = build / PEER_BINARY
    newest_source = max((src / name).stat().st_mtime for name in _SOURCES if (src / name).exists())
    if binary.is_file() and os.access(binary, os.X_OK) and binary.stat().st_mtime >= newest_source:
        return binary

    ok, why = mrpt_available()
    if not ok:
        raise MrptPeerError(f"cannot build {PEER_BINARY}: {why}")
    cmake = shutil.which("cmake") or "cmake"  # mrpt_available() found it
    cache_file = build / "CMakeCache.txt"
    configured = _configured_source(cache_file) if cache_file.exists() else None
    if configured is not None and configured != src:
        raise MrptPeerError(
            f"{build} was configured for {configured}, not {src}; use another build_dir or delete it"
        )
    build.mkdir(parents=True, exist_ok=True)
    if configured is None:
        _run_cmake(
            [cmake, "-S", str(src), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release"],
            "configuring the MRPT peer",
            timeout_s,
        )
    _run_cmake(
        [cmake, "--build", str(build), "-j", str(max(1, jobs))],
        "building the MRPT peer",
        timeout_s,
    )
    if not binary.is_file():
        raise MrptPeerError(f"cmake reported success but {binary} does not exist")
    # make may leave the old mtime when nothing needed relinking; mark it current.
    binary.touch()
    return binary


def run_mrpt(
    footprint_json: Path,
    scenes: dict[str, Path],
    paths: int,
    resolution: float,
    cache_dir: Path,
    repeats: int = 30,
    timeout_s: float = 1800,
    *,
    direction: str = "both",
    ref_distance: float = 4.0,
    v_max: float = 1.0,
    w_max: float = 1.0,
    build_dir: Path | None = None,
    binary: Path | None = None,
    source_dir: Path | None = None,
    dump_dir: Path | None = None,
) -> dict[str, Any]:
    """Runs the MRPT peer on ``scenes`` and returns its JSON result as a dict.

    ``footprint_json`` holds ``{"polygon": [[x, y], ...]}`` [m, robot frame];
    ``scenes`` maps a scene name to a CSV of obstacle points (header ``x,y`` [m]).
    ``paths`` is the total path count, split between a forward (K=+1) and a
    backward (K=-1) ``CPTG_DiffDrive_C`` when ``direction="both"``; ``resolution``
    is the grid cell [m]; ``ref_distance`` the path length [m]; ``v_max`` [m/s]
    and ``w_max`` [rad/s] the speeds.  MRPT's collision grid is cached in
    ``cache_dir``: the first run with new parameters builds it (minutes for 1000
    paths at 2 cm), later runs load it (``"cached": true``, ``"build_s": 0``).
    ``dump_dir``, if given, receives one CSV per scene with every path's free
    distance.

    The harness is built first (see :func:`build_peer`) unless ``binary`` is given;
    ``build_dir`` defaults to :func:`default_build_dir`.  Raises ``FileNotFoundError``
    for missing inputs, ``ValueError`` for bad arguments, and :class:`MrptPeerError`
    (a ``RuntimeError``) with the harness's stderr when it fails or runs past
    ``timeout_s`` [s].
    """
    footprint = Path(footprint_json)
    if not footprint.is_file():
        raise FileNotFoundError(f"footprint {footprint} does not exist")
    if not scenes:
        raise ValueError("give at least one scene")
    for name, csv in scenes.items():
        if not name or "=" in name:
            raise ValueError(f"scene name {name!r} must be non-empty and hold no '='")
        if not Path(csv).is_file():
            raise FileNotFoundError(f"scene {name}: {csv} does not exist")
    if direction not in ("both", "forward", "backward"):
        raise ValueError(f"direction must be 'both', 'forward' or 'backward', not {direction!r}")
    if paths < (2 if direction == "both" else 1):
        raise ValueError(f"paths = {paths} is too few for direction={direction!r}")
    if not resolution > 0 or not ref_distance > 0 or not v_max > 0 or not w_max > 0:
        raise ValueError("resolution, ref_distance, v_max and w_max must be > 0")
    if repeats < 1:
        raise ValueError(f"repeats = {repeats} must be >= 1")

    exe = (
        Path(binary)
        if binary is not None
        else build_peer(
            build_dir if build_dir is not None else default_build_dir(source_dir),
            source_dir,
        )
    )
    options = {
        "--footprint": str(footprint),
        "--paths": str(paths),
        "--resolution": repr(float(resolution)),
        "--ref-distance": repr(float(ref_distance)),
        "--v-max": repr(float(v_max)),
        "--w-max": repr(float(w_max)),
        "--direction": direction,
        "--cache-dir": str(Path(cache_dir)),
        "--repeats": str(repeats),
    }
    args = [str(exe)]
    for flag, value in options.items():
        args += [flag, value]
    for name, csv in scenes.items():
        args += ["--scene", f"{name}={csv}"]
    if dump_dir is not None:
        args += ["--dump-tp", str(dump_dir)]
    try:
        proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired as e:
        raise MrptPeerError(
            f"{PEER_BINARY} ran past {timeout_s:.0f} s (a first build of MRPT's "
            "grid takes minutes; raise timeout_s)"
        ) from e
    except OSError as e:
        raise MrptPeerError(f"{exe} could not start: {e}") from e
    if proc.returncode != 0:
        raise MrptPeerError(f"{PEER_BINARY} failed (exit {proc.returncode}):\n{_tail(proc.stderr)}")
    try:
        result: dict[str, Any] = json.loads(proc.stdout)
    except json.JSONDecodeError as e:
        raise MrptPeerError(f"{PEER_BINARY} printed no valid JSON ({e}):\n{_tail(proc.stdout)}") from e
    return result


def _main(argv: list[str] | None = None) -> int:
    """``python -m radhar.bench.mrpt``: run the peer and print its JSON."""
    parser = argparse.ArgumentParser(prog="python -m radhar.bench.mrpt", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only say whether MRPT is available")
    parser.add_argument("--footprint", type=Path)
    parser.add_argument("--scene", action="append", default=[], metavar="NAME=CSV")
    parser.add_argument("--paths", type=int, default=1000)
    parser.add_argument("--resolution", type=float, default=0.02)
    parser.add_argument("--cache-dir", type=Path, default=Path(".cache/mrpt"))
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--direction", default="both", choices=("both", "forward", "backward"))
    parser.add_argument("--build-dir", type=Path)
    ns = parser.parse_args(argv)
    ok, info = mrpt_available()
    if ns.check:
        print(info)
        return 0 if ok else 1
    if ns.footprint is None or not ns.scene:
        parser.error("--footprint and at least one --scene NAME=CSV are required")
    scenes: dict[str, Path] = {}
    for item in ns.scene:
        name, sep, csv = item.partition("=")
        if not sep:
            parser.error(f"--scene {item!r}: expected NAME=CSV")
        scenes[name] = Path(csv)
    try:
        result = run_mrpt(
            ns.footprint,
            scenes,
            ns.paths,
            ns.resolution,
            ns.cache_dir,
            ns.repeats,
            direction=ns.direction,
            build_dir=ns.build_dir,
        )
    except (MrptPeerError, OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
