"""The messages between the page and the server, and the check every page message passes.

Every message is one JSON object in a WebSocket text frame. The page sends
(:data:`PAGE_MESSAGES`):

==================  =======================================================================
``type``            fields
==================  =======================================================================
``joystick``        ``forward``, ``turn``: deflection in [-1, 1] (turn > 0 = left)
``policy``          ``policy``: ``none`` or components of :data:`POLICY_COMPONENTS` joined by ``+``
``scenario``        ``scenario``: one of the names the server offered in ``hello``
``reset``           (none): the same scenario and policy from its start
``record``          ``on``: true starts recording the drive as an episode log, false stops
``replay``          ``log``: one of the log names the server offered; ``speed`` (optional)
                    in (0, 10] (1 = real time)
``replay_control``  ``action``: ``play``, ``pause`` or ``restart``; ``speed`` (optional)
``drive``           (none): leave a replay and drive again
``ping``            ``id``: an integer in [0, 2**31); answered by ``pong`` with the same id
==================  =======================================================================

The server sends ``hello`` (scenarios, policies, logs and ``logs_refused``: the logs
folder's files not offered, each with its reason; path set), ``map`` (once per episode
or replay, with the ``chair`` that drives in it -- its preset, its footprints by posture
and its drive axle, see :func:`radhar.web.session.chair_message`; a replay's says what a
cut log ``recovered``), ``state`` (about
25 times a second), ``logs`` (the lists again, after a recording), ``recording`` (``on``,
``file``, ``ticks`` and the ``reason`` a recording ended when the person did not end
it), ``pong`` and ``notice`` (``level``, ``text``) messages (see :mod:`radhar.web.session`).

:func:`parse_message` checks a page message completely -- its size, that it is a JSON
object without NaN or infinity, that ``type`` is one of the fixed set, that it has
exactly the fields of its type, that numbers are finite, real (not bool) and in range
and that strings are in the allowed sets -- and raises :class:`MessageError` with the
reason otherwise. Nothing from a page reaches the core without passing it.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from typing import Any

from radhar import _core
from radhar.io.limits import loads_json

__all__ = [
    "MAX_MESSAGE_BYTES",
    "PAGE_MESSAGES",
    "POLICY_COMPONENTS",
    "MessageError",
    "check_policy",
    "parse_message",
]

#: Largest page message accepted [bytes of UTF-8]; larger ones are dropped unread.
MAX_MESSAGE_BYTES = 4096
#: Components of a shared-control policy; a policy is ``none`` or some of them joined by
#: ``+``: the core's (``radhar::assist::POLICY_COMPONENTS``), in its order.
POLICY_COMPONENTS: tuple[str, ...] = tuple(_core.POLICY_COMPONENTS)
#: Fastest replay [times real time].
MAX_REPLAY_SPEED = 10.0
#: Replay control actions.
REPLAY_ACTIONS: tuple[str, ...] = ("play", "pause", "restart")

#: The page's message types and their fields: name -> (kind, required).
PAGE_MESSAGES: dict[str, dict[str, tuple[str, bool]]] = {
    "joystick": {"forward": ("deflection", True), "turn": ("deflection", True)},
    "policy": {"policy": ("policy", True)},
    "scenario": {"scenario": ("scenario", True)},
    "reset": {},
    "record": {"on": ("bool", True)},
    "replay": {"log": ("log", True), "speed": ("speed", False)},
    "replay_control": {"action": ("action", True), "speed": ("speed", False)},
    "drive": {},
    "ping": {"id": ("id", True)},
}


class MessageError(ValueError):
    """A page message that is dropped: the reason says what is wrong with it."""


def _reject_constant(name: str) -> Any:
    raise MessageError(f"{name} is not allowed")


def _show(value: Any, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _real(value: Any, field: str, lo: float, hi: float, *, lo_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MessageError(f"{field} must be a number, got {_show(value)}")
    # Compare before converting: a huge int would overflow float().
    if not (lo < value if lo_open else lo <= value) or not value <= hi:
        left = "(" if lo_open else "["
        raise MessageError(f"{field} must be in {left}{lo:g}, {hi:g}], got {_show(value)}")
    x = float(value)
    if not math.isfinite(x):  # pragma: no cover - excluded by the range check
        raise MessageError(f"{field} must be finite")
    return x


def check_policy(value: Any) -> str:
    """A policy name, checked by the core's own grammar (``radhar::assist::Policy``):
    ``none`` or distinct :data:`POLICY_COMPONENTS` joined by ``+``; returns its
    canonical form (the components in the core's order).

    :raises MessageError: anything else, with the core's reason.
    """
    if not isinstance(value, str) or not 0 < len(value) <= 80:
        raise MessageError(f"policy must be a short string, got {_show(value)}")
    try:
        return _core.parse_policy(value)
    except ValueError as e:
        raise MessageError(str(e)) from None


def parse_message(
    data: str | bytes,
    *,
    scenarios: Collection[str] = (),
    logs: Collection[str] = (),
) -> dict[str, Any]:
    """Checks one page message; returns it as a dict of checked, normalised values.

    :param data: the WebSocket frame's text (bytes are refused: the protocol is text).
    :param scenarios: the scenario names this server offers.
    :param logs: the episode log names this server offers for replay.
    :raises MessageError: the message is too large, not JSON, not an object, of an
        unknown type, lacks or adds a field, or has a value of the wrong kind or out
        of range. The reason names the field.
    """
    if not isinstance(data, str):
        raise MessageError("binary frames are not part of the protocol")
    if len(data) > MAX_MESSAGE_BYTES or len(data.encode("utf-8", "surrogatepass")) > MAX_MESSAGE_BYTES:
        raise MessageError(f"message of {len(data)} characters is larger than {MAX_MESSAGE_BYTES} bytes")
    try:
        doc = loads_json(data, parse_constant=_reject_constant)
    except MessageError as e:
        raise MessageError(f"malformed JSON: {e}") from None
    except RecursionError:
        raise MessageError("malformed JSON: nested too deeply") from None
    except ValueError as e:  # JSONDecodeError, too many digits
        raise MessageError(f"malformed JSON: {e}") from None
    if not isinstance(doc, Mapping):
        raise MessageError(f"a message is a JSON object, got {type(doc).__name__}")
    kind = doc.get("type")
    if not isinstance(kind, str) or kind not in PAGE_MESSAGES:
        raise MessageError(f"type must be one of {', '.join(PAGE_MESSAGES)}, got {_show(kind)}")
    fields = PAGE_MESSAGES[kind]
    extra = sorted(k for k in doc if k != "type" and k not in fields)
    if extra:
        raise MessageError(f"{kind}: unknown field {_show(extra[0])}")
    out: dict[str, Any] = {"type": kind}
    for name, (what, required) in fields.items():
        if name not in doc:
            if required:
                raise MessageError(f"{kind}: missing field {name!r}")
            continue
        value = doc[name]
        field = f"{kind}.{name}"
        if what == "deflection":
            out[name] = _real(value, field, -1.0, 1.0)
        elif what == "speed":
            out[name] = _real(value, field, 0.0, MAX_REPLAY_SPEED, lo_open=True)
        elif what == "id":
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**31:
                raise MessageError(f"{field} must be an integer in [0, 2**31), got {_show(value)}")
            out[name] = value
        elif what == "bool":
            if not isinstance(value, bool):
                raise MessageError(f"{field} must be true or false, got {_show(value)}")
            out[name] = value
        elif what == "policy":
            try:
                out[name] = check_policy(value)
            except MessageError as e:
                raise MessageError(f"{field}: {e}") from None
        else:
            allowed = {"scenario": scenarios, "log": logs, "action": REPLAY_ACTIONS}[what]
            if not isinstance(value, str) or value not in allowed:
                raise MessageError(f"{field} must be one of the offered names, got {_show(value)}")
            out[name] = value
    return out
