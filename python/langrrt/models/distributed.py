"""Data-parallel training across processes (`torchrun --nproc-per-node N -m langrrt train ...`):
each rank takes its shard of every batch, and the summed gradients are all-reduced, so a step on
N ranks is the step one process takes on the union of their shards (gloo on CPU; NCCL would
serve CUDA tensors, which training does not use yet).

Not the DistributedDataParallel wrapper: the network is assembled per command, so each rank's
graph uses other word modules on each step, and the loss is a sum over a variable number of
frames normalised by the batch's total. One flat all-reduce of every gradient (zeros for the
modules a rank did not use) after backward keeps that exact where the wrapper would need
find_unused_parameters and a mean over ranks.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class Ranks:
    """This process's place among the training processes."""

    rank: int = 0  #: this process's rank
    world: int = 1  #: how many there are

    @property
    def main(self) -> bool:
        """Whether this rank writes checkpoints, records and progress (rank 0)."""
        return self.rank == 0

    def shard(self, batch: list) -> list:
        """This rank's part of a batch: every world-th item from its rank on."""
        return batch[self.rank::self.world]

    def sum(self, value: float) -> float:
        """The sum of `value` over the ranks."""
        if self.world == 1:
            return value
        t = torch.tensor([value], dtype=torch.float64)
        dist.all_reduce(t)
        return float(t.item())

    def any(self, flag: bool) -> bool:
        """Whether any rank's flag is set (so that all ranks take the same branch)."""
        return self.sum(float(flag)) > 0

    def close(self) -> None:
        """Leaves the process group (torchrun's processes exit after)."""
        if self.world > 1 and dist.is_initialized():
            dist.destroy_process_group()

    def barrier(self) -> None:
        if self.world > 1:
            dist.barrier()

    def broadcast_parameters(self, module: torch.nn.Module) -> None:
        """Rank 0's weights on every rank."""
        if self.world > 1:
            for p in module.state_dict().values():
                dist.broadcast(p, 0)

    def all_reduce_gradients(self, params: list[torch.nn.Parameter]) -> None:
        """Every parameter's gradient summed over the ranks, in one flat buffer. A parameter that
        no rank's modules used keeps no gradient, as in one process (Adam then leaves it alone);
        one that only some used counts zero on the others."""
        if self.world == 1:
            return
        used = torch.tensor([float(p.grad is not None) for p in params])
        grads = [p.grad if p.grad is not None else torch.zeros_like(p) for p in params]
        flat = torch.cat([g.reshape(-1) for g in grads] + [used])
        dist.all_reduce(flat)
        k = 0
        for p, g, anyone in zip(params, grads, flat[-len(params):].tolist()):
            n = g.numel()
            p.grad = flat[k:k + n].view_as(p) if anyone else None  # views of the one buffer
            k += n


def from_environment() -> Ranks:
    """The ranks torchrun describes (RANK, WORLD_SIZE, and its rendezvous), the process group
    initialised on first call (gloo); one rank where the environment names none."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return Ranks()
    if not dist.is_initialized():
        dist.init_process_group("gloo")
    return Ranks(dist.get_rank(), dist.get_world_size())


def _entry(rank: int, fn, world: int, store: str, result: str, args: tuple) -> None:
    dist.init_process_group("gloo", init_method=f"file://{store}", rank=rank, world_size=world)
    ranks = Ranks(rank, world)
    try:
        value = fn(ranks, *args)
        if rank == 0:
            torch.save(value, result)
    finally:
        ranks.close()


def spawn(fn, world: int, *args):
    """fn(ranks, *args) on `world` fresh processes, a gloo group over a file store (torchrun's
    work on one machine, for tests and benchmarks); rank 0's return value. fn must be importable."""
    import tempfile

    import torch.multiprocessing as mp

    with tempfile.TemporaryDirectory() as tmp:
        store, result = f"{tmp}/store", f"{tmp}/result.pt"
        mp.spawn(_entry, args=(fn, world, store, result, args), nprocs=world, join=True)
        return torch.load(result, weights_only=False)


__all__ = ["Ranks", "from_environment", "spawn"]
