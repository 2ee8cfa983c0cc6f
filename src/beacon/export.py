"""``python -m beacon.export ckpt=PATH [merge=true] [out=DIR]``: the small export of a trained stage
(:mod:`beacon.lit.export`), or with ``merge=true`` the self-contained merged one; written into ``out``, else
``hydra.run.dir`` when given, else beside the checkpoint's ``checkpoints/`` folder (``export/`` or
``export_merged/``). A Hydra app of its own options only (conf/export.yaml).
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from beacon.cli import output_dir
from beacon.config import command
from beacon.lit.checkpoint import load_stage
from beacon.lit.export import export, export_merged


@command("export")
def main(cfg: DictConfig) -> None:
    if not cfg.ckpt:
        raise SystemExit("usage: python -m beacon.export ckpt=PATH [merge=true] [out=DIR]")
    checkpoint = Path(cfg.ckpt)
    module = load_stage(checkpoint)
    out = output_dir(cfg.out, checkpoint.resolve().parents[1] / ("export_merged" if cfg.merge else "export"))
    print(f"wrote {export_merged(module, out) if cfg.merge else export(module, out)}")


if __name__ == "__main__":
    main()
