"""``python -m beacon.baselines.export_prompts [split=val] [mode=oracle_view] [out=DIR] [n=0]``: what an external
image-space model needs to be scored under the zero-shot protocol.

Writes ``out/images/<sample_id>_v<k>.png`` (the views the mode allows) and ``out/prompts.jsonl``, one line per
sample: ``sample_id``, ``mode``, ``views``, ``images``, ``instruction`` and the prompt in RoboPoint's and
RoboRefer's formats (both ask for normalised ``[(x1, y1), ...]`` tuples). Run the model on each line and write its
answers as ``{"sample_id", "view", "answer"}`` (``view`` is the line's single view in ``oracle_view`` mode; in
``all_views`` mode the prompt asks the model to start its answer with the image index, ``"2: [(0.4, 0.6)]"``, and
``view`` may be left out), then score them with ``python -m beacon.eval baseline=jsonl baseline.path=FILE``.

``out`` is, unless given, ``hydra.run.dir`` when that is given, else ``<paths.runs_dir>/prompts/<split>-<mode>/`` (a
Hydra app of ``paths`` and ``data``, conf/baselines.export_prompts.yaml).
"""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import DictConfig
from rich.progress import track

from beacon.baselines.image_space import MODES, visible_views
from beacon.cli import output_dir
from beacon.config import command
from beacon.geometry import VIEW_NAMES

POINT_FORMAT = (
    "Your answer should be formatted as a list of tuples, i.e. [(x1, y1), (x2, y2), ...], where each tuple "
    "contains the x and y coordinates of a point satisfying the conditions above. The coordinates should be "
    "between 0 and 1, indicating the normalized pixel locations of the points in the image."
)


def prompts(instruction: str, views: list[int]) -> dict[str, str]:
    """The RoboPoint and RoboRefer prompts for an instruction over the given views (by index)."""
    task = f"Point to the place on the floor where a robot should go to follow this instruction: {instruction}."
    if len(views) > 1:
        names = ", ".join(f"image {k} is the {VIEW_NAMES[k]} view" for k in views)
        task += f" The images are the robot's surround views ({names}); start your answer with the image index, e.g. 2:"
    return {"robopoint": f"<image>\n{task} {POINT_FORMAT}", "roborefer": f"{task} {POINT_FORMAT}"}


def export_prompts(dataset, out: str | Path, mode: str = "oracle_view", limit: int = 0) -> Path:
    """Write the images and ``prompts.jsonl`` for the first ``limit`` samples (0: all); returns the JSONL path."""
    import matplotlib.pyplot as plt

    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    count = len(dataset) if limit <= 0 else min(limit, len(dataset))
    path = out / "prompts.jsonl"
    with open(path, "w") as handle:
        for index in track(range(count), description=f"exporting {count} prompts"):
            sample = dataset[index]
            views = visible_views(sample, mode)
            images = []
            for k in views:
                image = out / "images" / f"{sample['sample_id']}_v{k}.png"
                plt.imsave(image, sample["rgb"][k])
                images.append(str(image.relative_to(out)))
            line = {
                "sample_id": sample["sample_id"],
                "mode": mode,
                "views": views,
                "images": images,
                "instruction": sample["instruction"],
                **prompts(sample["instruction"], views),
            }
            handle.write(json.dumps(line) + "\n")
    return path


@command("baselines.export_prompts")
def main(cfg: DictConfig) -> None:
    from beacon.data import open_split

    out = output_dir(cfg.out, Path(str(cfg.paths.runs_dir)) / "prompts" / f"{cfg.split}-{cfg.mode}")
    try:
        path = export_prompts(open_split(cfg.data.root, cfg.split), out, cfg.mode, int(cfg.n))
    except ValueError as error:
        raise SystemExit(f"beacon.baselines.export_prompts: {error}") from None
    print(f"wrote {path} and {out / 'images'}")


if __name__ == "__main__":
    main()
