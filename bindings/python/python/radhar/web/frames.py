"""Oversized WebSocket messages dropped without closing the connection.

aiohttp closes a WebSocket (code 1009) when a message exceeds its ``max_msg_size``.
The page's protocol promises the opposite: a bad message, a too large one included, is
dropped and the page stays connected. :class:`FrameFilter` sits in front of aiohttp's
frame reader and parses only the frame headers (RFC 6455, section 5.2): a data message
whose payload passes :data:`~radhar.web.server.FRAME_LIMIT` is skipped as its bytes
arrive -- never buffered, so a frame of any size costs the server no memory -- and
reported through a callback; every other byte reaches aiohttp's reader unchanged, which
checks everything else (masking, opcodes, UTF-8, control frames).

The fragments of a message are held here until its last one (at most the limit, so the
memory stays bounded): a message is passed on whole or dropped whole, never cut.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["FrameFilter", "install"]

_FIN = 0x80
_CONTROL = 0x08  # opcodes 8..15: close, ping, pong (never fragmented, at most 125 bytes)
_CONTINUATION = 0x0


class FrameFilter:
    """A payload parser for aiohttp's protocol that drops messages over `limit` bytes.

    :param inner: aiohttp's ``WebSocketReader`` (``feed_data``, ``feed_eof``); its own
        ``max_msg_size`` must be above `limit`, so that what passes here passes there.
    :param limit: largest message payload passed on [bytes].
    :param on_drop: called with the dropped message's payload size [bytes] (the size so
        far when it was dropped) once its last frame has gone by.
    """

    def __init__(self, inner: Any, limit: int, on_drop: Callable[[int], None]) -> None:
        self.inner = inner
        self.limit = limit
        self.on_drop = on_drop
        self._head = bytearray()  # a frame header still arriving
        self._left = 0  # payload bytes of the current frame still to come
        self._mode = "head"  # head | pass | hold | skip
        self._fin = False
        self._held = bytearray()  # the current message's frames, until its last
        self._message_bytes = 0  # the current message's payload so far
        self._dropping = False  # the current message is being dropped

    def feed_eof(self) -> None:
        self.inner.feed_eof()

    def feed_data(self, data: bytes | bytearray | memoryview) -> tuple[bool, bytes]:
        """Takes bytes off the wire; returns what aiohttp's reader returned (eof, tail)."""
        out = bytearray()
        view = memoryview(data)
        while view:
            if self._mode == "head":
                view = self._read_head(view, out)
                continue
            n = min(self._left, len(view))
            chunk, view = view[:n], view[n:]
            self._left -= n
            if self._mode == "pass":
                out += chunk
            elif self._mode == "hold":
                self._held += chunk
            if self._left == 0:
                self._end_frame(out)
        if out:
            return self.inner.feed_data(bytes(out))  # type: ignore[no-any-return]
        return False, b""

    def _read_head(self, view: memoryview, out: bytearray) -> memoryview:
        need = _header_size(self._head) if len(self._head) >= 2 else 2
        while len(self._head) < need and view:
            self._head.append(view[0])
            view = view[1:]
            if len(self._head) >= 2:
                need = _header_size(self._head)
        if len(self._head) < need:
            return view  # the rest of the header comes with the next bytes
        head, self._head = bytes(self._head), bytearray()
        self._fin = bool(head[0] & _FIN)
        opcode = head[0] & 0x0F
        self._left = _payload_size(head)
        if opcode & _CONTROL:
            self._mode = "pass"  # interleaved with fragments: passed on at once
            out += head
        else:
            if opcode != _CONTINUATION and self._dropping:
                self._end_drop()  # a new message ends the one being dropped
            if opcode == _CONTINUATION and not (self._held or self._dropping):
                self._mode = "pass"  # a continuation of nothing: aiohttp's reader refuses it
                out += head
            elif opcode != _CONTINUATION and self._held:
                self._release(out)  # a message inside another: aiohttp's reader refuses it
                self._mode = "pass"
                out += head
            else:
                if opcode != _CONTINUATION:
                    self._message_bytes = 0
                self._message_bytes += self._left
                if self._dropping or self._message_bytes > self.limit:
                    self._dropping = True
                    self._held = bytearray()
                    self._mode = "skip"
                else:
                    self._mode = "hold"
                    self._held += head
        if self._left == 0:
            self._end_frame(out)
        return view

    def _end_frame(self, out: bytearray) -> None:
        mode, self._mode = self._mode, "head"
        if mode == "pass" or not self._fin:
            return
        if mode == "hold":
            self._release(out)
        else:  # skip: the last frame of a dropped message
            self._end_drop()

    def _end_drop(self) -> None:
        self._dropping = False
        size, self._message_bytes = self._message_bytes, 0
        self.on_drop(size)

    def _release(self, out: bytearray) -> None:
        out += self._held
        self._held = bytearray()
        self._message_bytes = 0


def _header_size(head: bytearray) -> int:
    """Bytes of a frame header from its first two [bytes]."""
    n = head[1] & 0x7F
    return 2 + (2 if n == 126 else 8 if n == 127 else 0) + (4 if head[1] & 0x80 else 0)


def _payload_size(head: bytes) -> int:
    """A frame's payload length [bytes] from its whole header."""
    n = head[1] & 0x7F
    if n == 126:
        return int.from_bytes(head[2:4], "big")
    if n == 127:
        return int.from_bytes(head[2:10], "big") & 0x7FFF_FFFF_FFFF_FFFF
    return n


def install(request: Any, limit: int, on_drop: Callable[[int], None]) -> bool:
    """Puts a :class:`FrameFilter` in front of the reader of a prepared WebSocket.

    aiohttp has no public hook for its frame reader, so this replaces the protocol's
    ``_payload_parser`` (present in aiohttp 3.x). Returns False, changing nothing, where
    that attribute is missing or not a reader: oversized messages then close the
    connection, as aiohttp does.
    """
    protocol = getattr(request, "protocol", None)
    inner = getattr(protocol, "_payload_parser", None)
    if inner is None or not hasattr(inner, "feed_data") or isinstance(inner, FrameFilter):
        return False
    protocol._payload_parser = FrameFilter(inner, limit, on_drop)  # type: ignore[union-attr]
    return True
