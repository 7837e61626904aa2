"""Node-local buffers between a Ray worker and the parameter server, in shared memory.

On the parameter server's node a worker hands its gradients and observations over, and
takes the new weights back, through one file in ``/dev/shm`` that both processes map,
instead of through Ray's object store, and signals each update through two FIFOs beside
it (:mod:`~sumo_rl_drive.a3c.node_signal`) instead of a Ray call. (With the paper's nets
that is 2.2 MB each way per rollout; on two cores the object store's copies and
bookkeeping took about a third of the CPU, and the Ray call itself about 0.4 ms on each
side.)

The file holds the gradient buffer, the observations, the call's request and reply (a few
numbers), and two weight buffers, written in turn, so weights a worker holds for its next
rollout are never overwritten by the update it sends meanwhile (one update in flight per
worker, :class:`~sumo_rl_drive.a3c.ray_backend.RayLink`). The worker creates the file and
its FIFOs, the parameter server maps and opens them, then the worker unlinks them: the
memory lives as long as either mapping and no file is left behind, whatever ends them
(but a worker killed in the milliseconds between making the files and unlinking them,
which leaves its ``sumo-rl-drive-exchange-*`` files in ``/dev/shm``).
Nothing here imports Ray."""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sumo_rl_drive.a3c.networks import Actor, Critic
from sumo_rl_drive.a3c.node_signal import fifo_paths, make_fifos

SHM_DIR = Path("/dev/shm")
_PREFIX = "sumo-rl-drive-exchange-"


@dataclass(frozen=True)
class ExchangeSizes:
    """What an exchange file holds room for: both networks' parameters and buffers, and a
    rollout's observations (``t_max`` rows of ``obs_size``)."""

    n_params: int
    n_buffers: int
    obs_len: int  # t_max * obs_size

    @classmethod
    def of(cls, actor: Actor, critic: Critic, t_max: int) -> ExchangeSizes:
        """The sizes for these networks and rollouts of up to ``t_max`` steps."""
        nets = (actor, critic)
        return cls(
            sum(p.numel() for net in nets for p in net.parameters()),
            sum(b.numel() for net in nets for b in net.buffers()),
            t_max * actor.obs_size,
        )

    def parts(self) -> list[tuple[str, type, int]]:
        """(name, dtype, count) in file order: float64 and int64 first, so every view
        stays aligned."""
        return [
            ("buffers0", np.float64, self.n_buffers), ("buffers1", np.float64, self.n_buffers),
            ("done", np.int64, 1), ("request", np.int64, 3), ("reply", np.int64, 3),
            ("grads", np.float32, self.n_params),
            ("params0", np.float32, self.n_params), ("params1", np.float32, self.n_params),
            ("obs", np.float32, self.obs_len),
        ]  # fmt: skip

    def bytes(self) -> int:
        return sum(np.dtype(dtype).itemsize * n for _, dtype, n in self.parts())


@dataclass(frozen=True)
class ExchangeBuffers:
    """Views of one exchange file: both networks' parameters (float32) and buffers
    (float64) flat, actor first, in the wire format of
    :data:`~sumo_rl_drive.a3c.parameter_server.FlatWeights`."""

    grads: np.ndarray  # float32 (n_params,): the worker's last rollout's gradients
    obs: np.ndarray  # float32 (obs_len,): that rollout's observations, row after row
    params: tuple[np.ndarray, np.ndarray]  # float32 (n_params,) each: weights, in turn
    buffers: tuple[np.ndarray, np.ndarray]  # float64 (n_buffers,) each, with params
    # updates the server has finished through this file: a worker reads it to see
    # whether its call is back without waiting (its reply FIFO is what it waits on)
    done: np.ndarray  # int64 (1,)
    request: np.ndarray  # int64 (3,): the call's (has_grads, n_obs, steps asked)
    reply: np.ndarray  # int64 (3,): its answer (weight buffer, first step, step count)


def _views(path: str | Path, sizes: ExchangeSizes) -> ExchangeBuffers:
    mem = np.memmap(path, dtype=np.uint8, mode="r+", shape=(sizes.bytes(),))
    views: dict[str, np.ndarray] = {}
    offset = 0
    for name, dtype, n in sizes.parts():
        end = offset + np.dtype(dtype).itemsize * n
        views[name] = mem[offset:end].view(dtype)
        offset = end
    return ExchangeBuffers(
        grads=views["grads"], obs=views["obs"], done=views["done"],
        request=views["request"], reply=views["reply"],
        params=(views["params0"], views["params1"]),
        buffers=(views["buffers0"], views["buffers1"]),
    )  # fmt: skip


def create_exchange(
    sizes: ExchangeSizes, directory: Path = SHM_DIR
) -> tuple[str, ExchangeBuffers] | None:
    """A new exchange file in ``directory``, its FIFOs (:mod:`~sumo_rl_drive.a3c.node_signal`)
    and its views; ``None`` where they cannot be made (no ``/dev/shm``, full, read-only):
    the caller uses the object store."""
    try:
        fd, path = tempfile.mkstemp(prefix=_PREFIX, dir=directory)
    except OSError:
        return None
    try:
        # the pages reserved now: a full tmpfs fails here (ENOSPC), not later as a
        # SIGBUS on writing to the mapping
        os.posix_fallocate(fd, 0, sizes.bytes())
        views = _views(path, sizes)
    except (OSError, ValueError):
        os.unlink(path)
        return None
    finally:
        os.close(fd)
    if not make_fifos(path):
        os.unlink(path)
        return None
    return path, views


def open_exchange(path: str | Path, sizes: ExchangeSizes) -> ExchangeBuffers:
    """Map the exchange file a worker made (its sizes must be this learner's)."""
    size = os.path.getsize(path)
    if size != sizes.bytes():
        raise ValueError(f"exchange file {path}: {size} bytes, the learner needs {sizes.bytes()}")
    return _views(path, sizes)


def remove_exchange(path: str | Path) -> None:
    """Unlink the file and its FIFOs once both sides have them open (the mappings and the
    open FIFOs stay valid)."""
    for name in (str(path), *fifo_paths(path)):
        try:
            os.unlink(name)
        except FileNotFoundError:
            pass
