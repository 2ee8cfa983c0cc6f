"""The Predictor on one val sample (docs/predictor.md):
python experiments/predictor/example.py CKPT [DATA_ROOT] [OUT_PNG] [INDEX]"""

import sys

from beacon import Predictor
from beacon.data import open_split
from beacon.viz.heatmap_figure import render_prediction

defaults = ["", "data/procedural", "docs/images/predictor.png", "41"]
checkpoint, root, out, index = sys.argv[1:] + defaults[len(sys.argv) - 1 :]

predictor = Predictor.from_checkpoint(checkpoint)  # a Stage-2 checkpoint or export folder
sample = open_split(root, "val")[int(index)]
affordance = predictor.predict(
    sample["rgb"], sample["depth"], sample["intrinsics"], sample["cam_to_agent"], sample["instruction"]
)
print(f"“{sample['instruction']}”: target {affordance.target_xy.round(2)} (p = {affordance.score:.2f})")
print("modes (x, y, p):", [tuple(round(v, 2) for v in mode) for mode in affordance.modes])
render_prediction(sample, affordance.target_xy, affordance.heatmap, out, title="Predictor")
