"""Command-line arguments of the light entry points: Hydra-style config overrides plus a few own options."""

from __future__ import annotations

from omegaconf import DictConfig

from beacon.config import compose


def parse(argv: list[str], options: dict[str, str]) -> tuple[DictConfig, dict[str, str]]:
    """Split ``argv`` into this command's ``key=value`` options (``options``: key -> default) and config overrides;
    returns the composed config and the options."""
    own = dict(options)
    overrides = []
    for argument in argv:
        key, _, value = argument.partition("=")
        if key in options:
            own[key] = value
        else:
            overrides.append(argument)
    return compose(overrides), own
