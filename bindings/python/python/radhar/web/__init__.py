"""``radhar drive``: drive the simulated wheelchair yourself, in the browser.

A local web server (:mod:`radhar.web.server`) serves one page (``static/``) on which a
person drives the simulated chair in real time with the keyboard or a gamepad, under any
shared-control policy, sees the map, the chair, the laser scans, the path set shaded by
collision-free length or by posterior probability, the recognised plan, the joystick and
the guidance force, the visual-guidance display and live metrics; records drives as
episode logs (MCAP) that ``radhar learn`` fits; and replays recorded or benchmark
episodes. Each page drives its own episode (:mod:`radhar.web.session`); every message
from a page is checked (:mod:`radhar.web.protocol`) before anything acts on it.

From the command line: ``radhar drive [SCENARIO] [--policy P] [--port N] [--no-browser]
[--replay FILE.mcap] [--logs DIR] [--bench DIR]``; from Python: :func:`main`, or
:func:`add_cli` to add the ``drive`` command to an ``argparse`` sub-parser set.

``radhar sim`` is the old name of ``radhar drive``, kept for one release: it runs the same
and says on stderr that it is deprecated (:data:`DEPRECATED`). "sim" names the simulator
(:mod:`radhar.sim`, ``radhar bench sim``), not this page.

Needs ``aiohttp`` (``pip install aiohttp``).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import warnings
from collections.abc import Sequence
from typing import Any

__all__ = [
    "DEFAULT_POLICY",
    "DEFAULT_PORT",
    "DEFAULT_SCENARIO",
    "DEPRECATED",
    "add_arguments",
    "add_cli",
    "main",
    "run_drive",
]

#: The port served by default (``--port 0`` takes any free one).
DEFAULT_PORT = 8765
#: The scenario a page starts with.
DEFAULT_SCENARIO = "corridor"
#: The policy a page starts under: guidance felt in the hand, the limiter as a net.
DEFAULT_POLICY = "haptic+safety_limiter"
#: The folder drives are recorded into (and offered for replay from).
DEFAULT_LOGS = "radhar-drives"
#: The command's name.
COMMAND = "drive"
#: Old names of the command, each kept for one release, and the line each prints on stderr.
DEPRECATED = {
    "sim": "radhar: warning: 'radhar sim' is deprecated and will be removed in the next release; "
    "use 'radhar drive' (same options)",
}

DESCRIPTION = (
    "Start a local web server and open a page on which you drive the simulated wheelchair "
    "in real time with the keyboard (arrows or WASD, space stops) or a gamepad, under any "
    "assistance policy; record drives as episode logs (MCAP) for 'radhar learn'; replay "
    "recorded or benchmark episodes. Ctrl-C stops the server."
)


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number (0..65535)") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{text} is not a port number (0..65535; 0 takes a free one)")
    return value


def _policy(text: str) -> str:
    from .protocol import MessageError, check_policy

    try:
        return check_policy(text)
    except MessageError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _pages(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if not 1 <= value <= 64:
        raise argparse.ArgumentTypeError(f"{text!r}: give 1..64 pages")
    return value


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Adds the options of ``radhar drive`` to `p`."""
    p.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        metavar="SCENARIO",
        help=f"built-in name or scenario YAML to drive (default {DEFAULT_SCENARIO}); the page switches between all",
    )
    p.add_argument(
        "--policy",
        type=_policy,
        default=DEFAULT_POLICY,
        help=f"assistance to start with: none, or safety_limiter, plan_assist, haptic, visual joined by + "
        f"(default {DEFAULT_POLICY}); the page switches it while driving",
    )
    p.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1, this machine only)"
    )
    p.add_argument(
        "--port", type=_port, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT}; 0 takes a free one)"
    )
    p.add_argument("--no-browser", action="store_true", help="do not open a browser (headless use)")
    p.add_argument("--seed", type=int, default=0, help="seed of every episode's random sources (default 0)")
    p.add_argument(
        "--replay",
        metavar="FILE.mcap",
        action="append",
        default=[],
        help="an episode log to replay (repeatable); pages start replaying the first",
    )
    p.add_argument(
        "--logs",
        metavar="DIR",
        default=DEFAULT_LOGS,
        help=f"folder where drives are recorded and whose .mcap files the page can replay (default {DEFAULT_LOGS})",
    )
    p.add_argument(
        "--bench",
        metavar="DIR",
        action="append",
        default=[],
        help="benchmark results (suite.json + trajectories.npz, e.g. bench-results) whose episodes the page can "
        "replay (repeatable)",
    )
    p.add_argument("--max-pages", type=_pages, default=8, help="most pages connected at once (default 8)")
    p.add_argument("-v", "--verbose", action="store_true", help="log every page's connection and actions")


def run_drive(args: argparse.Namespace) -> int:
    """Runs ``radhar drive`` with parsed arguments; returns the exit status (0 after Ctrl-C)."""
    try:
        import aiohttp  # noqa: F401
    except ImportError:
        raise OSError("radhar drive needs the 'aiohttp' package: pip install aiohttp") from None
    from .server import run
    from .session import Catalogue

    logger = logging.getLogger("radhar.web")
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("radhar drive: %(levelname)s %(message)s"))
        logger.addHandler(handler)
        logger.propagate = False
    logger.setLevel(logging.INFO if args.verbose else logging.WARNING)
    builtin = args.scenario
    from radhar import sim

    if builtin not in sim.scenario_names() and not os.path.isfile(builtin):
        raise ValueError(
            f"unknown scenario {builtin!r}: give one of {', '.join(sim.scenario_names())} or a scenario file"
        )
    extra = [] if builtin in sim.scenario_names() else [builtin]
    catalogue = Catalogue(extra, logs_dir=args.logs, replay=args.replay, bench_dirs=args.bench)
    names = catalogue.scenario_names()
    scenario = (
        builtin if builtin in names else next(n for n in names if catalogue.scenario_files[n] == builtin)
    )
    replay = os.path.basename(args.replay[0]) if args.replay else None
    run(
        catalogue,
        scenario,
        args.policy,
        host=args.host,
        port=args.port,
        open_browser=not args.no_browser,
        seed=args.seed,
        replay=replay,
        max_pages=args.max_pages,
    )
    return 0


def _deprecated(name: str) -> Any:
    """The handler of the old name `name`: its line on stderr, then ``radhar drive``."""

    def run(args: argparse.Namespace) -> int:
        print(DEPRECATED[name], file=sys.stderr, flush=True)
        return run_drive(args)

    return run


def run_sim(args: argparse.Namespace) -> int:
    """The old name of :func:`run_drive`, kept for one release."""
    warnings.warn("radhar.web.run_sim is deprecated: use run_drive", DeprecationWarning, stacklevel=2)
    return run_drive(args)


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Adds the ``drive`` command, and its deprecated alias ``sim``, to `subparsers` (from
    ``parser.add_subparsers()``); returns the ``drive`` parser. The handler is stored as
    ``handler`` in the parsed namespace, as ``radhar.cli`` expects."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        COMMAND, help="drive the simulated wheelchair yourself in the browser", description=DESCRIPTION
    )
    add_arguments(p)
    p.set_defaults(handler=run_drive, prog=p.prog)
    for old in DEPRECATED:
        q: argparse.ArgumentParser = subparsers.add_parser(
            old,
            help=f"deprecated alias of '{COMMAND}' (removed in the next release)",
            description=f"Deprecated: the old name of 'radhar {COMMAND}', removed in the next release. "
            + DESCRIPTION,
        )
        add_arguments(q)
        q.set_defaults(handler=_deprecated(old), prog=q.prog)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``radhar drive`` on its own: parses `argv` (default ``sys.argv[1:]``), serves, returns the exit status.

    An error prints ``radhar drive: error: <message>`` and returns 2 (bad input) or 1 (anything
    the system refuses: a port in use, an unreadable file); Ctrl-C returns 130.
    """
    parser = argparse.ArgumentParser(prog="radhar drive", description=DESCRIPTION)
    add_arguments(parser)
    args = parser.parse_args(sys.argv[1:] if argv is None else list(argv))
    try:
        return run_drive(args)
    except KeyboardInterrupt:
        return 130
    except OSError as e:
        text = f"{os.fspath(e.filename)}: {e.strerror}" if e.filename is not None and e.strerror else str(e)
        print(f"radhar drive: error: {text}", file=sys.stderr)
        return 1
    except ValueError as e:
        print(f"radhar drive: error: {e}", file=sys.stderr)
        return 2
