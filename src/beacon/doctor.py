"""``python -m beacon.doctor [paths.*=...]``: the first thing to run when something is off.

Prints Python and package versions, whether the torch-scatter extension imports and agrees with the native
backend, whether the CPU runs bf16 natively, the accelerators torch sees, the offline flags, and the data and
weights paths of the config (a Hydra app of ``paths``, conf/doctor.yaml; it writes no file).
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import sys
from pathlib import Path

import torch
from omegaconf import DictConfig

from beacon.config import command

PACKAGES = (
    "beacon-nav",
    "torch",
    "torchvision",
    "lightning",
    "hydra-core",
    "omegaconf",
    "transformers",
    "peft",
    "timm",
    "torchmetrics",
    "wandb",
    "numpy",
    "scipy",
    "torch-scatter",
)
OFFLINE_FLAGS = ("HF_HUB_OFFLINE", "TRANSFORMERS_OFFLINE", "HF_DATASETS_OFFLINE", "WANDB_MODE", "WANDB_DISABLED")


def package_versions() -> dict[str, str]:
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def scatter_check() -> str:
    """'ok (...)' when torch-scatter imports and matches the native backend on a small case, else why not."""
    from beacon.geometry.scatter import get_backend, torch_scatter_available

    if not torch_scatter_available():
        return "not installed (backend 'torch' is used; `make setup` builds it)"
    try:
        src = torch.randn(1000, 8)
        index = torch.randint(0, 50, (1000,))
        native, extension = get_backend("torch"), get_backend("torch_scatter")
        worst = max(
            float((native.scatter(src, index, 50, r) - extension.scatter(src, index, 50, r)).abs().max())
            for r in ("sum", "mean", "max")
        )
    except Exception as error:  # an extension built against another torch fails here, not at import
        return f"broken: {type(error).__name__}: {error}"
    return f"ok (agrees with native torch to {worst:.1e})"


def cpu_bf16() -> str:
    """Whether this CPU runs bf16 natively (AVX512-BF16 or AMX), where ``trainer.precision=bf16-mixed`` pays."""
    capability = torch.backends.cpu.get_cpu_capability()
    if torch.backends.mkldnn.is_available() and torch.ops.mkldnn._is_mkldnn_bf16_supported():
        return f"native ({capability}): trainer.precision=bf16-mixed makes CPU steps cheaper (docs/benchmarks.md)"
    return f"emulated ({capability}): keep trainer.precision=32-true on this CPU"


def accelerators() -> list[str]:
    found = []
    if torch.cuda.is_available():
        for i in range(torch.cuda.device_count()):
            found.append(f"cuda:{i} {torch.cuda.get_device_name(i)}")
    if getattr(torch.backends, "mps", None) is not None and torch.backends.mps.is_available():
        found.append("mps")
    return found or ["none (CPU only)"]


def config_paths(cfg: DictConfig) -> dict[str, str]:
    return {key: str(Path(str(cfg.paths[key])).resolve()) for key in ("data_dir", "runs_dir", "weights_dir")}


def report(cfg: DictConfig) -> list[tuple[str, str, str]]:
    """Rows (section, item, value) of the doctor's report; the paths are those of ``cfg``."""
    rows = [("system", "python", sys.version.split()[0]), ("system", "platform", platform.platform())]
    rows += [("package", name, version) for name, version in package_versions().items()]
    rows.append(("backend", "torch-scatter", scatter_check()))
    rows.append(("backend", "torch threads", str(torch.get_num_threads())))
    rows.append(("backend", "CPU bf16", cpu_bf16()))
    rows += [("accelerator", "device", name) for name in accelerators()]
    rows += [("offline", flag, os.environ.get(flag, "(unset)")) for flag in OFFLINE_FLAGS]
    for key, path in config_paths(cfg).items():
        rows.append(("paths", key, f"{path} ({'exists' if Path(path).exists() else 'missing'})"))
    return rows


@command("doctor")
def main(cfg: DictConfig) -> None:
    from beacon.terminal import print_table

    print_table("beacon doctor", ("section", "item", "value"), report(cfg))


if __name__ == "__main__":
    main()
