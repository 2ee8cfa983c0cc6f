"""The component catalogue.

A *kind* is a family of interchangeable components (scatter backends, gates, heads, ...) with one interface,
declared once with :func:`define_kind`. A component joins its kind with the ``@register(kind, name)``
decorator; importing its module is what registers it. Configs name classes by import path (``_target_``), so
the registry is never needed to build a model: it exists to list what is there, to reject duplicates, and to
drive the contract tests and the registry↔YAML parity test.

``python -m beacon.registry`` prints the catalogue (it takes no option: anything else is refused, with the usage).
"""

from __future__ import annotations

import difflib
import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")

#: Packages whose modules hold registered components; :func:`load_all` imports every module under them.
COMPONENT_PACKAGES: tuple[str, ...] = ("beacon.geometry", "beacon.models")


class RegistryError(LookupError):
    """A kind or component name that does not exist, or a name registered twice."""


@dataclass(frozen=True)
class Kind:
    """A family of interchangeable components sharing one interface (a ``typing.Protocol``)."""

    name: str
    protocol: type
    description: str


@dataclass(frozen=True)
class Entry:
    """One registered component."""

    kind: str
    name: str
    cls: type

    @property
    def import_path(self) -> str:
        return f"{self.cls.__module__}.{self.cls.__qualname__}"

    @property
    def source_file(self) -> str:
        """The file that defines the class, relative to the repository root (``src/beacon/...``)."""
        module = self.cls.__module__.split(".")
        return "/".join(["src", *module]) + ".py"

    @property
    def config_file(self) -> str:
        """Where its Hydra config lives, relative to the repository root."""
        return f"conf/model/{self.kind}/{self.name}.yaml"


@dataclass
class Registry:
    """Kinds and their components. The module-level functions use one shared instance."""

    kinds: dict[str, Kind] = field(default_factory=dict)
    entries: dict[str, dict[str, Entry]] = field(default_factory=dict)

    def define_kind(self, name: str, protocol: type, description: str) -> Kind:
        existing = self.kinds.get(name)
        if existing is not None:
            if existing.protocol is protocol:
                return existing
            raise RegistryError(f"kind {name!r} is already defined with protocol {existing.protocol!r}")
        kind = Kind(name, protocol, description)
        self.kinds[name] = kind
        self.entries[name] = {}
        return kind

    def register(self, kind: str, name: str) -> Callable[[type[T]], type[T]]:
        self._kind(kind)

        def decorator(cls: type[T]) -> type[T]:
            taken = self.entries[kind].get(name)
            if taken is not None and taken.cls is not cls:
                raise RegistryError(
                    f"{kind} {name!r} is already registered by {taken.import_path}; "
                    f"{cls.__module__}.{cls.__qualname__} needs another name"
                )
            self.entries[kind][name] = Entry(kind, name, cls)
            return cls

        return decorator

    def get(self, kind: str, name: str) -> type:
        entries = self.entries[self._kind(kind).name]
        if name not in entries:
            raise RegistryError(_unknown(f"{kind} component", name, sorted(entries)))
        return entries[name].cls

    def names(self, kind: str) -> list[str]:
        return sorted(self.entries[self._kind(kind).name])

    def all_entries(self) -> list[Entry]:
        return [e for kind in sorted(self.entries) for _, e in sorted(self.entries[kind].items())]

    def _kind(self, kind: str) -> Kind:
        if kind not in self.kinds:
            raise RegistryError(_unknown("kind", kind, sorted(self.kinds)))
        return self.kinds[kind]


def _unknown(what: str, name: str, available: list[str]) -> str:
    message = f"unknown {what} {name!r}; available: {', '.join(available) or '(none)'}"
    close = difflib.get_close_matches(name, available, n=1)
    return message + (f". Did you mean {close[0]!r}?" if close else "")


REGISTRY = Registry()


def define_kind(name: str, protocol: type, description: str) -> Kind:
    """Declare a kind of component with its interface and a one-line description."""
    return REGISTRY.define_kind(name, protocol, description)


def register(kind: str, name: str) -> Callable[[type[T]], type[T]]:
    """Class decorator: ``@register("scatter", "torch")`` adds the class to the catalogue."""
    return REGISTRY.register(kind, name)


def get(kind: str, name: str) -> type:
    """The class registered as ``name`` of ``kind``; unknown names list the available ones."""
    load_all()
    return REGISTRY.get(kind, name)


def names(kind: str) -> list[str]:
    """Sorted names registered for ``kind``."""
    load_all()
    return REGISTRY.names(kind)


def kinds() -> list[Kind]:
    load_all()
    return [REGISTRY.kinds[k] for k in sorted(REGISTRY.kinds)]


def entries() -> list[Entry]:
    load_all()
    return REGISTRY.all_entries()


def load_all(packages: tuple[str, ...] = COMPONENT_PACKAGES) -> None:
    """Import every module under the component packages so that all components are registered."""
    for package_name in packages:
        try:
            package = importlib.import_module(package_name)
        except ModuleNotFoundError as error:
            if error.name == package_name:  # a package that does not exist yet holds no components
                continue
            raise
        for info in pkgutil.walk_packages(package.__path__, prefix=package_name + "."):
            importlib.import_module(info.name)


def catalogue_rows(repo_root: Path | None = None) -> list[dict[str, Any]]:
    """One row per component: kind, name, class import path, source file, config file (and whether it exists)."""
    from beacon.config import CONFIG_DIR

    root = repo_root or CONFIG_DIR.parent  # the folder holding conf/: the repository, or the installed package
    return [
        {
            "kind": e.kind,
            "name": e.name,
            "class": e.import_path,
            "source": e.source_file,
            "config": e.config_file,
            "config_exists": (root / e.config_file).is_file(),
        }
        for e in entries()
    ]


def main() -> None:
    from beacon.terminal import print_table

    print_table(
        "beacon component kinds",
        ("kind", "interface", "description"),
        [(k.name, k.protocol.__name__, k.description) for k in kinds()],
    )
    print_table(
        "registered components",
        ("kind", "name", "class", "source file", "config file"),
        [
            (
                r["kind"],
                r["name"],
                r["class"].rpartition(".")[2],
                r["source"],
                r["config"] if r["config_exists"] else f"{r['config']} (missing)",
            )
            for r in catalogue_rows()
        ],
    )


if __name__ == "__main__":
    import argparse

    # It takes no config and no option: anything else is refused with the usage.
    argparse.ArgumentParser(prog="python -m beacon.registry", description="Print the component catalogue.").parse_args()
    # Run through the imported module, not this ``__main__`` copy, so there is one shared REGISTRY.
    from beacon.registry import main as registry_main

    registry_main()
