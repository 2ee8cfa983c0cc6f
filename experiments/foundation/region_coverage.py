"""How much of the oracle 1 m geodesic disc about each target the supervised region covers, by family.

The supervised region is cut from a traversability estimate (docs/data.md, region supervision), not the simulator's
map; this gives, per family of a split, the median, the 10th percentile and the share of samples under 15% of the
share :func:`landmark_ladder.region_coverage` measures::

    python experiments/foundation/region_coverage.py --split val --out FILE.json
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the ladder beside this script
from landmark_ladder import region_coverage

from beacon.data import open_split
from beacon.geometry import BEVGrid


def by_family(dataset, grid: BEVGrid) -> dict[str, dict[str, float]]:
    """{family: {count, median, p10, under_15}} of the samples' coverage (shares 0–1)."""
    shares = defaultdict(list)
    for k in range(len(dataset)):
        sample = dataset[k]
        shares[sample["family"]].append(region_coverage(sample, grid))
    return {
        family: {
            "count": len(values),
            "median": round(float(np.median(values)), 3),
            "p10": round(float(np.percentile(values, 10)), 3),
            "under_15": round(float(np.mean(np.asarray(values) < 0.15)), 3),
        }
        for family, values in sorted(shares.items())
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="data/procedural")
    parser.add_argument("--split", default="val")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    dataset = open_split(args.data, args.split)
    grid = BEVGrid(float(dataset.grid["extent_m"]), float(dataset.grid["cell_m"]))
    report = {"data": args.data, "split": args.split, "by_family": by_family(dataset, grid)}
    print(json.dumps(report, indent=1))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    main()
