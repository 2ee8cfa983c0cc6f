"""Using a trained model on a robot: ``from beacon import Predictor``.

    predictor = Predictor.from_checkpoint("runs/.../stage2/checkpoints/last.ckpt")   # or an export folder
    affordance = predictor.predict(rgb, depth, intrinsics, cam_to_agent, "go behind the red sofa")
    affordance.target_xy, affordance.score, affordance.modes, affordance.heatmap

    several = predictor.predict(rgb, depth, intrinsics, cam_to_agent, ["go to the door", "go left of the bed"])

Inputs, for one sample (a batch adds a leading B and takes a list of instructions; one observation with a list of
instructions asks each of them about the same views, which are encoded once): ``rgb`` uint8 (V, H, W, 3)
channels last, ``depth`` (V, H, W) z-depth in metres, ``intrinsics`` (V, 3, 3), ``cam_to_agent`` (V, 4, 4) rigid
camera-to-agent transforms (x forward, y left, z up; docs/geometry.md), numpy arrays or tensors. They are checked by
:func:`beacon.data.validate.check_batch`: anything unusable is an :class:`~beacon.data.validate.InputError` naming
the argument; NaN / infinite / negative depth is treated as invalid and counted in ``Affordance.invalid_depth``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from beacon.data.validate import InputError, check_batch
from beacon.geometry import VIEW_NAMES, BEVGrid


@dataclass
class Affordance:
    """One prediction. ``heatmap`` (G, G) probabilities (None for point heads; row = +x forward, column = +y
    left), ``target_xy`` (2,) agent-frame metres (the argmax cell centre, or the regressed point), ``score`` the
    probability at the target (NaN for point heads), ``modes`` up to k (x, y, probability) peaks after
    non-maximum suppression, strongest first, ``invalid_depth`` the depth values treated as invalid."""

    heatmap: np.ndarray | None
    target_xy: np.ndarray
    score: float
    modes: list[tuple[float, float, float]]
    invalid_depth: int


def heatmap_modes(
    probability: torch.Tensor, grid: BEVGrid, k: int, radius_m: float
) -> list[tuple[float, float, float]]:
    """Up to ``k`` peaks of a (G, G) map: repeatedly take the maximum and suppress every cell within ``radius_m``
    (Euclidean, between cell centres) of it. Returns (x, y, probability) in metres, strongest first."""
    if k < 1:
        return []
    centres = grid.cell_centers().double()  # (G, G, 2)
    remaining = probability.detach().double().clone()
    modes = []
    for _ in range(k):
        flat = int(torch.argmax(remaining))
        value = float(remaining.flatten()[flat])
        if not np.isfinite(value) or value < 0:
            break
        row, col = divmod(flat, grid.size)
        xy = centres[row, col]
        modes.append((float(xy[0]), float(xy[1]), float(probability[row, col])))
        near = torch.linalg.vector_norm(centres - xy, dim=-1) <= radius_m + 1e-9
        remaining[near] = -1.0
    return modes


def _tensor(name: str, value, dtype: torch.dtype | None = None) -> torch.Tensor:
    if isinstance(value, np.ndarray):
        value = torch.from_numpy(np.ascontiguousarray(value))
    if not isinstance(value, torch.Tensor):
        raise InputError(f"{name} must be a numpy array or a torch tensor, got {type(value).__name__}")
    return value if dtype is None else value.to(dtype)


class Predictor:
    """A Stage-2 model in eval mode on ``device``, with input checks; see the module docstring."""

    def __init__(self, module, device: str | torch.device = "cpu") -> None:
        self.device = torch.device(device)
        self.module = module.to(self.device).eval()
        self.model = self.module.model
        self.grid = self.module.grid

    @classmethod
    def from_checkpoint(cls, path: str | Path, device: str | torch.device = "cpu") -> Predictor:
        """A Stage-2 Lightning checkpoint (read with ``weights_only=True``) or an export folder."""
        path = Path(path)
        if path.is_dir():
            from beacon.lit.export import load_export

            module = load_export(path)
            if not hasattr(module, "model"):
                raise ValueError(f"{path} is a Stage-1 export; the Predictor needs a Stage-2 model")
        else:
            from beacon.lit.checkpoint import load_stage2

            module = load_stage2(path)
        return cls(module, device)

    @torch.no_grad()
    def predict(
        self,
        rgb,
        depth,
        intrinsics,
        cam_to_agent,
        instruction: str | list[str],
        top_k: int = 3,
        nms_radius_m: float = 0.5,
    ) -> Affordance | list[Affordance]:
        """One sample (``instruction`` a str) -> an Affordance; a batch, or one observation asked several
        instructions (a list) -> a list of them."""
        single = isinstance(instruction, str)
        given = {"rgb": rgb, "depth": depth, "intrinsics": intrinsics, "cam_to_agent": cam_to_agent}
        tensors = {name: _tensor(name, value) for name, value in given.items()}
        one_observation = tensors["rgb"].ndim == 4
        if single:
            instruction = [instruction]
        if one_observation:
            tensors = {name: value[None].repeat(len(instruction), *[1] * value.ndim) for name, value in tensors.items()}
        rgb = tensors["rgb"]
        if rgb.ndim != 5 or rgb.shape[-1] != 3 or (single and not one_observation):
            layout = "(V, H, W, 3)" if single else "(B, V, H, W, 3) or (V, H, W, 3)"
            raise InputError(f"rgb must be {layout} uint8, channels last; got {tuple(given['rgb'].shape)}")
        raw_depth = tensors["depth"].float()
        invalid = (~torch.isfinite(raw_depth) | (raw_depth < 0)).flatten(1).sum(1).tolist() if raw_depth.ndim else []
        batch = check_batch(
            {
                "rgb": rgb.permute(0, 1, 4, 2, 3).contiguous(),
                "depth": raw_depth,
                "intrinsics": tensors["intrinsics"].float(),
                "cam_to_agent": tensors["cam_to_agent"].float(),
                "instruction": list(instruction),
            },
            num_views=len(VIEW_NAMES),
        )
        if one_observation:
            batch["observation"] = torch.zeros(len(instruction), dtype=torch.int64)
        moved = {k: v.to(self.device) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}
        output = self.model(moved)
        xy = self.model.predict_xy(output).float().cpu()
        probabilities = output.head.probability()
        results = []
        for b in range(len(instruction)):
            if probabilities is None:
                heatmap, score, modes = None, float("nan"), [(float(xy[b, 0]), float(xy[b, 1]), float("nan"))]
            else:
                probability = probabilities[b].cpu()
                cell = self.grid.xy_to_cell(xy[b].double())
                heatmap, score = probability.numpy(), float(probability[int(cell[0]), int(cell[1])])
                modes = heatmap_modes(probability, self.grid, top_k, nms_radius_m)
            results.append(Affordance(heatmap, xy[b].numpy(), score, modes, int(invalid[b])))
        return results[0] if single else results
