"""Limits of radhar's text readers, so that a small hostile file costs little.

* :data:`MAX_DEPTH` -- nesting of JSON arrays/objects and YAML sequences/mappings;
  deeper input is refused before the parser recurses into it (Python's parsers
  recurse: 1000 levels give a ``RecursionError``);
* :data:`MAX_YAML_NODES` -- values of a YAML document once its aliases are expanded:
  a few hundred bytes of nested aliases (the "billion laughs") expand to billions of
  values when the document is walked or copied.

Each check raises :class:`LimitError` (a ``ValueError``) with the reason, naming the
limit, and the 1-based line and column where it was passed; the readers put their
file name in front.
"""

from __future__ import annotations

import json
import re
from typing import Any

__all__ = ["MAX_DEPTH", "MAX_YAML_NODES", "LimitError", "check_json_depth", "load_yaml", "loads_json"]

#: Deepest nesting of arrays/objects (JSON) or sequences/mappings (YAML) a reader takes.
MAX_DEPTH = 64
#: Most values a YAML document may hold, its aliases expanded (a suite holds hundreds).
MAX_YAML_NODES = 100_000


class LimitError(ValueError):
    """Input past one of this module's limits: `reason` names it; `line` and `column`
    (1-based, or None) say where."""

    def __init__(self, reason: str, line: int | None = None, column: int | None = None) -> None:
        self.reason, self.line, self.column = reason, line, column
        where = (
            "" if line is None else f"line {line}" + ("" if column is None else f", column {column}") + ": "
        )
        super().__init__(where + reason)


def _depth_reason() -> str:
    return f"nested deeper than {MAX_DEPTH} levels (radhar's readers take at most {MAX_DEPTH})"


# A JSON string (an unterminated one runs to the end) or a bracket: the depth scan
# steps over everything else inside the regular expression engine.
_JSON_TOKENS = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"?|[\[\]{}]', re.DOTALL)


def check_json_depth(text: str) -> None:
    """Raises :class:`LimitError` where `text` (JSON) nests arrays and objects deeper
    than :data:`MAX_DEPTH`; one pass over the text, strings skipped. Text with at most
    :data:`MAX_DEPTH` brackets in all is passed without a scan."""
    if text.count("[") + text.count("{") <= MAX_DEPTH:
        return
    depth = 0
    for m in _JSON_TOKENS.finditer(text):
        c = m.group()
        if c in "[{":
            depth += 1
            if depth > MAX_DEPTH:
                k = m.start()
                line = text.count("\n", 0, k) + 1
                raise LimitError(_depth_reason(), line, k - text.rfind("\n", 0, k))
        elif c in "]}":
            depth -= 1


def loads_json(text: str, **kwargs: Any) -> Any:
    """``json.loads(text, **kwargs)`` within :data:`MAX_DEPTH`.

    :raises LimitError: nested too deeply (checked before parsing).
    :raises json.JSONDecodeError: malformed JSON (both are ``ValueError``).
    """
    check_json_depth(text)
    return json.loads(text, **kwargs)


def load_yaml(text: str) -> Any:
    """``yaml.safe_load(text)`` within :data:`MAX_DEPTH` and :data:`MAX_YAML_NODES`.

    The depth is checked on the event stream (which PyYAML produces without
    recursion) before the document is composed; the expanded size on the composed
    graph, each node counted once with its size (linear, however the aliases nest).
    Raises ``yaml.YAMLError`` for malformed YAML and :class:`LimitError`.
    """
    import yaml  # type: ignore[import-untyped]

    depth = 0
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            depth += 1
            if depth > MAX_DEPTH:
                mark = event.start_mark
                raise LimitError(_depth_reason(), mark.line + 1, mark.column + 1)
        elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            depth -= 1
    node = yaml.compose(text, Loader=yaml.SafeLoader)
    if node is None:
        return None
    sizes: dict[int, int] = {}

    def size(n: Any) -> int:
        # Recursion is bounded by MAX_DEPTH (checked above).
        known = sizes.get(id(n))
        if known is not None:
            return known
        total = 1
        if isinstance(n, yaml.SequenceNode):
            total += sum(size(v) for v in n.value)
        elif isinstance(n, yaml.MappingNode):
            total += sum(size(k) + size(v) for k, v in n.value)
        sizes[id(n)] = total
        if total > MAX_YAML_NODES:
            mark = n.start_mark
            raise LimitError(
                f"expands to more than {MAX_YAML_NODES} values through its aliases (*name) "
                f"(radhar's readers take at most {MAX_YAML_NODES})",
                mark.line + 1,
                mark.column + 1,
            )
        return total

    size(node)
    return yaml.safe_load(text)
