"""The metric and the evaluation gathered over two gloo processes equal one process on the whole set — including
the padding duplicate that a distributed sampler adds to an uneven split."""

from __future__ import annotations

import queue as queues
import time

import numpy as np
import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from beacon.geometry import BEVGrid
from beacon.metrics import NavigationMetric, score_points
from tests.processes import POLL_S, STALL_S

GRID = BEVGrid(1.0, 0.25)
N = 11  # odd: DistributedSampler pads rank 1's shard with sample 0 again


def _data():
    rng = np.random.default_rng(3)
    maps = torch.from_numpy(rng.random((N, 8, 8)) > 0.3)
    target = torch.from_numpy(rng.random((N, 2)) * 2 - 1).float()
    pred = target + torch.from_numpy(rng.normal(size=(N, 2)) * 0.4).float()
    return pred, target, maps


def _worker(rank: int, init_file: str, queue) -> None:
    dist.init_process_group("gloo", init_method=f"file://{init_file}", rank=rank, world_size=2)
    pred, target, maps = _data()
    shard = [*range(rank, N, 2)] + ([0] if rank == 1 else [])  # 6 samples each, sample 0 twice overall
    index = torch.tensor(shard)
    metric = NavigationMetric(1.0, 0.25)
    metric.update(pred[index], target[index], maps[index], index)
    queue.put((rank, metric.compute()))
    dist.destroy_process_group()


def _gather(queue, processes) -> dict:
    """Every worker's (rank, result), waited on while the workers live, however slow the machine: fails when one
    dies first, or when all have ended or none has answered for tests.processes.STALL_S."""
    results, waiting_since = {}, time.monotonic()
    while len(results) < len(processes):
        try:
            rank, value = queue.get(timeout=POLL_S)
        except queues.Empty:
            failed = [p.exitcode for p in processes if p.exitcode not in (None, 0)]
            assert not failed, f"a worker exited with code {failed[0]} before answering"
            assert any(p.is_alive() for p in processes) or not queue.empty(), "the workers ended without answering"
            assert time.monotonic() - waiting_since < STALL_S, f"no worker answered for {STALL_S:.0f} s"
            continue
        results[rank], waiting_since = value, time.monotonic()
    return results


def test_metric_gathered_over_two_processes_equals_one_process(tmp_path) -> None:
    context = mp.get_context("spawn")
    queue = context.Queue()
    processes = [context.Process(target=_worker, args=(r, str(tmp_path / "init"), queue)) for r in range(2)]
    for p in processes:
        p.start()
    results = _gather(queue, processes)
    for p in processes:
        p.join()
        assert p.exitcode == 0
    expected = score_points(*_data(), GRID)
    assert results[0] == expected and results[1] == expected and expected["count"] == N


def test_repeated_indices_count_once_in_one_process() -> None:
    pred, target, maps = _data()
    metric = NavigationMetric(1.0, 0.25)
    metric.update(pred, target, maps, torch.arange(N))
    metric.update(pred[:3], target[:3] + 5.0, maps[:3], torch.arange(3))  # repeats (wrong on purpose): dropped
    assert metric.compute() == score_points(pred, target, maps, GRID)
