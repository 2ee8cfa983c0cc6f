"""``python -m beacon.viz.sample data.root=DIR index=K [split=train] [out=PATH]``: one sample as a picture.

Written to ``out``, else ``<split>-<index>.png`` in ``hydra.run.dir`` when given, else in ``<data.root>/viz/`` (a
Hydra app of ``paths`` and ``data``, conf/viz.sample.yaml).

Top: the four views with the target marked where it projects (it may be hidden behind what the view shows).
Bottom: the BEV oracle traversable map with the geodesic region supervision (green), the target (red star),
the counterfactual target (magenta), the agent (blue, facing up) and the pedestrians seen (orange).
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from beacon.cli import output_dir
from beacon.config import command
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


@command("viz.sample")
def main(cfg: DictConfig) -> None:
    sample = open_split(cfg.data.root, cfg.split)[int(cfg.index)]
    out = cfg.out or output_dir(None, Path(str(cfg.data.root)) / "viz") / f"{cfg.split}-{cfg.index}.png"
    print(f"wrote {render_sample(sample, out)}")


if __name__ == "__main__":
    main()
