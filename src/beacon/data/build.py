"""``python -m beacon.data.build [data=NAME] [data.*=...]``: build the dataset of the ``data`` config into ``data.root``
(a Hydra app of ``paths`` and ``data``, conf/data.build.yaml; it writes nothing else). What a build does:
:mod:`beacon.data.builder`.

    python -m beacon.data.build                                    # the default (≈ 12000 train / 1200 val)
    python -m beacon.data.build data.root=/tmp/tiny data.train_size=72 data.val_size=24
"""

from __future__ import annotations

from omegaconf import DictConfig

from beacon.config import command
from beacon.data.builder import build


@command("data.build")
def main(cfg: DictConfig) -> None:
    build(cfg.data)


if __name__ == "__main__":
    main()
