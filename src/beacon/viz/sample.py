"""``python -m beacon.viz.sample data.root=DIR index=K [split=val] [out=PATH]``: one sample as a picture.

Top: the four views with the target marked where it projects (it may be hidden behind what the view shows).
Bottom: the BEV oracle traversable map with the geodesic region supervision (green), the target (red star),
the counterfactual target (magenta), the agent (blue, facing up) and the pedestrians seen (orange).
"""

from __future__ import annotations

import sys
from pathlib import Path

from beacon.data.store import open_split
from beacon.geometry import BEVGrid


def render_sample(sample: dict, path: str | Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from beacon.viz.bev import draw_bev
    from beacon.viz.views import draw_views

    grid = BEVGrid(sample["grid_extent_m"], sample["grid_cell_m"])
    fig = plt.figure(figsize=(13, 7.2))
    top = [fig.add_subplot(2, 4, k + 1) for k in range(4)]
    bev = fig.add_subplot(2, 4, (6, 7))
    points = {"target": sample["target_xy"][None]}
    if sample.get("counterfactual"):
        points["counterfactual"] = [sample["counterfactual"]["target_xy"]]
    draw_views(top, sample["rgb"], sample["intrinsics"], sample["cam_to_agent"], {"target": points["target"]})
    draw_bev(
        bev,
        grid,
        sample["traversable"],
        region=sample["region_mask"],
        points={**points, "pedestrian": sample.get("pedestrians_xy", [])},
    )
    bev.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
    status = f"occluded ({sample['occlusion_cause']})" if sample["occluded"] else "visible"
    fig.suptitle(
        f"“{sample['instruction']}”  —  {sample['family']}/{sample['relation']}, target {status}\n"
        f"{sample['sample_id']}   Stage-1: {sample['stage1_answer']}",
        fontsize=11,
    )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> None:
    from beacon.cli import parse

    cfg, options = parse(list(sys.argv[1:] if argv is None else argv), {"index": "0", "split": "train", "out": ""})
    dataset = open_split(cfg.data.root, options["split"])
    index = int(options["index"])
    sample = dataset[index]
    out = options["out"] or Path(str(cfg.data.root)) / "viz" / f"{options['split']}-{index}.png"
    print(f"wrote {render_sample(sample, out)}")


if __name__ == "__main__":
    main()
