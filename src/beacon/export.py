"""``python -m beacon.export ckpt=PATH [merge=true] [out=DIR]``: the small export of a trained stage
(:mod:`beacon.lit.export`), or with ``merge=true`` the self-contained merged one; written beside the checkpoint's
``checkpoints/`` folder (``export/`` or ``export_merged/``) unless ``out`` is given.
"""

from __future__ import annotations

import sys
from pathlib import Path

from beacon.lit.checkpoint import load_stage
from beacon.lit.export import export, export_merged


def main(argv: list[str] | None = None) -> None:
    options = dict(a.partition("=")[::2] for a in (sys.argv[1:] if argv is None else argv))
    if "ckpt" not in options:
        raise SystemExit("usage: python -m beacon.export ckpt=PATH [merge=true] [out=DIR]")
    checkpoint = Path(options["ckpt"])
    module = load_stage(checkpoint)
    merge = options.get("merge", "false").lower() in ("true", "1", "yes")
    default = checkpoint.resolve().parents[1] / ("export_merged" if merge else "export")
    out = Path(options.get("out") or default)
    print(f"wrote {export_merged(module, out) if merge else export(module, out)}")


if __name__ == "__main__":
    main()
