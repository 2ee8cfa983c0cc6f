"""``python -m beacon.data.stats data.root=DIR [figure=PATH]``: what a built dataset contains, as tables and a figure.

Counts, occluded share, target-distance quantiles (all and occluded), instruction families, relations and
templates, occlusion causes, pedestrians, and what the filters dropped — computed from the manifest alone. The figure
goes to ``figure``, else to ``stats.png`` in ``hydra.run.dir`` when given, else in ``data.root`` (a Hydra app of
``paths`` and ``data``, conf/data.stats.yaml).
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from beacon.cli import output_dir
from beacon.config import command
from beacon.data.store import read_manifest

QUANTILES = (0.1, 0.25, 0.5, 0.75, 0.9)


def split_statistics(info: dict[str, Any]) -> dict[str, Any]:
    """Statistics of one split from its manifest entry."""
    records = [r for o in info["observations"] for r in o["summary"]]
    with_people = {o["observation_id"] for o in info["observations"] if o["pedestrians_visible"] > 0}
    distance = np.array([r["distance_m"] for r in records])
    occluded = np.array([r["occluded"] for r in records], dtype=bool)
    landmark = [r for r in records if r["family"] == "landmark"]

    def quantiles(values: np.ndarray) -> dict[str, float]:
        return {f"q{round(q * 100)}": round(float(np.quantile(values, q)), 2) for q in QUANTILES} if len(values) else {}

    return {
        "scenes": len(info["scenes"]),
        "observations": len(info["observations"]),
        "samples": len(records),
        "occluded_share": round(float(occluded.mean()), 4) if len(records) else 0.0,
        "distance_m": quantiles(distance),
        "distance_m_occluded": quantiles(distance[occluded]),
        "families": dict(Counter(r["family"] for r in records).most_common()),
        "relations": dict(Counter(r["relation"] for r in records).most_common()),
        "templates_used": len({r["template_id"] for r in records}),
        "occlusion_causes": dict(Counter(r["occlusion_cause"] for r in records if r["occluded"]).most_common()),
        "samples_with_pedestrians_share": round(
            sum(o["records"] for o in info["observations"] if o["observation_id"] in with_people)
            / max(len(records), 1),
            4,
        ),
        "landmark_with_counterfactual_share": round(
            sum(r["has_counterfactual"] for r in landmark) / max(len(landmark), 1), 4
        ),
        "rejected": info.get("rejected", {}),
        "invalid_depth_values": info.get("invalid_depth_values", 0),
        "build_seconds": info.get("build_seconds"),
    }


def statistics(root: str | Path) -> dict[str, dict[str, Any]]:
    manifest = read_manifest(root)
    return {split: split_statistics(info) for split, info in manifest["splits"].items()}


def tables(stats: dict[str, dict[str, Any]]) -> str:
    """Markdown tables of the statistics (the text ``stats`` prints and docs/data.md quotes)."""
    splits = list(stats)
    lines = ["| | " + " | ".join(splits) + " |", "|---|" + "---:|" * len(splits)]
    for key in (
        "scenes",
        "observations",
        "samples",
        "occluded_share",
        "samples_with_pedestrians_share",
        "landmark_with_counterfactual_share",
        "templates_used",
        "build_seconds",
    ):
        lines.append(f"| {key} | " + " | ".join(str(stats[s][key]) for s in splits) + " |")
    for key in ("distance_m", "distance_m_occluded"):
        lines.append(
            f"| {key} (q10/q25/median/q75/q90) | "
            + " | ".join("/".join(str(v) for v in stats[s][key].values()) for s in splits)
            + " |"
        )
    for key in ("families", "occlusion_causes", "rejected"):
        lines.append(
            f"| {key} | "
            + " | ".join(", ".join(f"{k} {v}" for k, v in stats[s][key].items()) or "none" for s in splits)
            + " |"
        )
    lines += ["", "| relation | " + " | ".join(splits) + " |", "|---|" + "---:|" * len(splits)]
    relations = sorted({r for s in splits for r in stats[s]["relations"]})
    for relation in relations:
        lines.append(
            f"| {relation} | " + " | ".join(str(stats[s]["relations"].get(relation, 0)) for s in splits) + " |"
        )
    return "\n".join(lines)


def figure(root: str | Path, path: str | Path) -> Path:
    """A PNG with target-distance histograms (all vs occluded), families and occlusion causes per split."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    manifest = read_manifest(root)
    splits = list(manifest["splits"])
    fig, axes = plt.subplots(len(splits), 3, figsize=(13, 3.4 * len(splits)), squeeze=False)
    for row, split in enumerate(splits):
        records = [r for o in manifest["splits"][split]["observations"] for r in o["summary"]]
        distance = np.array([r["distance_m"] for r in records])
        occluded = np.array([r["occluded"] for r in records], dtype=bool)
        bins = np.linspace(0, max(1.0, float(distance.max(initial=1.0))), 30)
        axes[row, 0].hist(distance, bins, alpha=0.6, label="all")
        axes[row, 0].hist(distance[occluded], bins, alpha=0.6, label="occluded")
        axes[row, 0].set(title=f"{split}: target distance (m)", xlabel="m", ylabel="samples")
        axes[row, 0].legend()
        for col, (key, title) in enumerate(
            (("family", "instruction family"), ("occlusion_cause", "occlusion cause")), 1
        ):
            counts = Counter(r[key] for r in records if key != "occlusion_cause" or r["occluded"])
            axes[row, col].bar(list(counts), list(counts.values()))
            axes[row, col].set(title=f"{split}: {title}")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


@command("data.stats")
def main(cfg: DictConfig) -> None:
    root = Path(str(cfg.data.root))
    stats = statistics(root)
    print(tables(stats))
    written = figure(root, cfg.figure or output_dir(None, root) / "stats.png")
    print(f"\nfigure: {written}")


if __name__ == "__main__":
    main()
