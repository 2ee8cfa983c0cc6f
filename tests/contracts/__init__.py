"""Contract tests: every registered component of a kind must pass its kind's contract.

A kind joins by adding a module here that defines ``KIND = "<kind>"`` and ``check(component) -> None``, where
``component`` is built from the component's own config file (``conf/model/<kind>/<name>.yaml``). The check
asserts the kind's Protocol: shapes, dtypes, gradients.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from typing import Any


def contracts() -> dict[str, Callable[[Any], None]]:
    """kind -> its contract check, collected from the modules of this package."""
    found = {}
    for info in pkgutil.iter_modules(__path__):
        module = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(module, "check"):
            found[module.KIND] = module.check
    return found
