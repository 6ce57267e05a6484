"""Python drivers of a suite: the class that ``class: "module:Class"`` or
``class: "file.py:Class"`` names, imported once per process.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Any

_CLASSES: dict[str, Any] = {}


def _load_class(spec: str) -> Any:
    """The class named ``"module:Class"`` or ``"/abs/file.py:Class"`` (cached per process)."""
    if spec in _CLASSES:
        return _CLASSES[spec]
    mod_name, _, attr = spec.rpartition(":")
    if mod_name.endswith(".py"):
        path = Path(mod_name)
        private = "_radhar_suite_driver_" + hashlib.sha256(str(path).encode()).hexdigest()[:12]
        module = sys.modules.get(private)
        if module is None:
            loader_spec = importlib.util.spec_from_file_location(private, path)
            if loader_spec is None or loader_spec.loader is None:
                raise ImportError(f"cannot import {path}")
            module = importlib.util.module_from_spec(loader_spec)
            sys.modules[private] = module
            try:
                loader_spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[private]
                raise
    else:
        module = importlib.import_module(mod_name)
    obj = module
    for part in attr.split("."):
        obj = getattr(obj, part)
    if not callable(obj):
        raise TypeError(f"{spec} is not a class")
    _CLASSES[spec] = obj
    return obj
