"""The learner's shared state behind a method interface, for workers without shared memory.

The Ray backend (:mod:`sumo_rl_drive.a3c.ray_backend`) runs one :class:`ParameterServer`
as an actor: it holds the actor and critic, their RMSprop statistics and the observation
statistics, hands out global step numbers, and applies each rollout's gradients the
moment they arrive (asynchronous, as A3C: no worker waits for another), returning the
fresh weights to the worker that sent them. Its update rule is the multiprocess path's
(:class:`~sumo_rl_drive.a3c.worker.SharedMemoryLink`): the rollout's observations merged
into the statistics, then one SharedRMSprop step per network with its (already clipped)
gradients (on the flat gradient as it came, without a copy onto ``.grad``). A rollout comes
in as arrays (:meth:`push_flat`, through Ray's object store) or, from a worker on the
server's node, through that worker's shared-memory exchange (:meth:`attach`; the server's
own thread answers its FIFO with :meth:`push_exchange`). Only :meth:`node_id` imports
Ray.
"""

from __future__ import annotations

import functools
import sys
import threading
from collections.abc import Callable, Sequence
from typing import Any, TypeVar, cast

import numpy as np
import torch

from sumo_rl_drive.a3c.checkpoint import all_finite, load_models_state, models_state
from sumo_rl_drive.a3c.config import AgentConfig
from sumo_rl_drive.a3c.flat_params import flat_copy, flat_grads, flat_view
from sumo_rl_drive.a3c.node_exchange import ExchangeBuffers, ExchangeSizes, open_exchange
from sumo_rl_drive.a3c.node_signal import SignalHub
from sumo_rl_drive.a3c.shared_models import build_shared_models
from sumo_rl_drive.a3c.update import set_learner_numerics

Weights = tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]
FlatWeights = tuple[np.ndarray, np.ndarray]
"""Both networks' parameters (float32) and buffers (float64) as two flat arrays, in
``parameters()`` / ``buffers()`` order, actor first: one pickle each instead of one per
tensor (:meth:`ParameterServer.flat_weights`, :func:`load_flat`)."""
"""The actor's and the critic's ``state_dict`` (parameters and observation statistics)."""
Grads = Sequence[torch.Tensor | None] | torch.Tensor
"""One network's gradients, in ``parameters()`` order (``None``: no gradient), or all of
them as one flat tensor in that order."""


_F = TypeVar("_F", bound=Callable[..., Any])


def _locked(method: _F) -> _F:
    """Run the method under the server's lock: Ray's calls and the exchange thread's
    updates take turns."""

    @functools.wraps(method)
    def wrapper(self: ParameterServer, *args: Any, **kwargs: Any) -> Any:
        with self._lock:
            return method(self, *args, **kwargs)

    return cast(_F, wrapper)


class ParameterServer:
    """The shared networks, optimizers and step counter of a run, behind methods.

    Updates through an exchange are answered by a thread of the server's own (a
    :class:`~sumo_rl_drive.a3c.node_signal.SignalHub`, started by the first :meth:`attach`),
    woken by the worker's FIFO, not by a Ray call; every method holds the server's lock,
    so each sees the state between two updates.
    """

    def __init__(
        self,
        agent: AgentConfig,
        obs_size: int,
        action_size: int,
        state: dict[str, Any],
        global_step: int,
        budget: int,
    ) -> None:
        set_learner_numerics()
        self.models = build_shared_models(agent, obs_size, action_size, seed=0)
        load_models_state(self.models, state)
        self.step, self.budget = global_step, budget
        self.obs_size, self.t_max = obs_size, agent.t_max
        self._exchanges: dict[str, ExchangeBuffers] = {}  # by key (the file's path)
        self._exchange_of: dict[int, str] = {}  # worker slot -> its launch's key
        self._turns: dict[str, int] = {}  # key -> the weight buffer written next
        # each network's parameters and buffers, listed once (they are never replaced:
        # loading a state copies into them)
        self._nets = [(list(net.parameters()), list(net.buffers()))
                      for net in (self.models.actor, self.models.critic)]  # fmt: skip
        self._n_actor = sum(p.numel() for p in self._nets[0][0])
        self._lock = threading.RLock()
        self._hub: SignalHub | None = None  # the exchanges' FIFOs and their thread

    @_locked
    def reserve(self, n: int) -> tuple[int, int]:
        """``(first, count)``: global steps ``first .. first + count - 1`` (1-based) are
        the caller's, ``count <= n``; ``count == 0`` once the budget is spent."""
        count = max(0, min(n, self.budget - self.step))
        first = self.step + 1
        self.step += count
        return first, count

    @_locked
    def global_step(self) -> int:
        """Steps handed out so far."""
        return self.step

    @_locked
    def weights(self) -> Weights:
        """Copies of the current actor and critic ``state_dict``."""
        return (
            {k: v.detach().clone() for k, v in self.models.actor.state_dict().items()},
            {k: v.detach().clone() for k, v in self.models.critic.state_dict().items()},
        )

    @_locked
    def apply(
        self, actor_grads: Grads | None, critic_grads: Grads | None, obs: torch.Tensor
    ) -> None:
        """One rollout's update: merge ``obs`` into the observation statistics, then (if
        given: ``None`` for a skipped, non-finite update) set the gradients and step both
        optimizers."""
        m = self.models
        for net in (m.actor, m.critic):
            if net.obs_norm is not None:
                net.obs_norm.update(obs)
        if actor_grads is not None and critic_grads is not None:
            for net, grads, opt in ((m.actor, actor_grads, m.actor_opt),
                                    (m.critic, critic_grads, m.critic_opt)):  # fmt: skip
                # one flat tensor: the step takes it as it is, without a copy onto .grad
                if not (isinstance(grads, torch.Tensor) and opt.step_flat(grads)):
                    _set_grads(net, grads)
                    opt.step()

    @_locked
    def push_flat(
        self, grads: np.ndarray | None, obs: np.ndarray, reserve: int
    ) -> tuple[FlatWeights, int, int]:
        """:meth:`apply` and :meth:`reserve` in one call, in the wire format of
        :func:`flatten_grads` / :func:`load_flat`: the worker's rollout in, the new weights
        and its next block of ``reserve`` global steps out."""
        self._apply_flat(grads, obs)
        return self.flat_weights(), *self.reserve(reserve)

    def node_id(self) -> str:
        """The Ray node this server runs on ("" outside Ray): a worker on the same node
        exchanges through shared memory (:meth:`attach`)."""
        try:
            import ray
        except ImportError:
            return ""
        return str(ray.get_runtime_context().get_node_id()) if ray.is_initialized() else ""

    @_locked
    def attach(self, worker: int, path: str) -> None:
        """Map the exchange file (:mod:`~sumo_rl_drive.a3c.node_exchange`) of worker slot
        ``worker``'s launch and open its FIFOs (the worker has opened its ends); ``path``
        is its key in :meth:`push_exchange`. The slot's earlier launch's exchange is let
        go (a call still queued from it fails)."""
        earlier = self._exchange_of.get(worker)
        if earlier is not None:  # forgotten, then its FIFOs closed (as the hub does)
            self._let_go(earlier)
            self._hub_of().remove(earlier)
        buffers = open_exchange(path, self.exchange_sizes())
        self._hub_of().add(path, path)  # (raising: nothing kept)
        self._exchanges[path] = buffers
        self._exchange_of[worker], self._turns[path] = path, 0

    def close(self) -> None:
        """Let every exchange go and end the thread that serves them (Ray's end of the
        actor's process does as much)."""
        if self._hub is not None:
            self._hub.close()
            self._hub = None
        with self._lock:
            for key in list(self._exchanges):
                self._let_go(key)

    def _hub_of(self) -> SignalHub:
        """The thread that answers the exchanges' FIFOs, started with the first."""
        if self._hub is None:
            # the thread's updates flush denormals as the server's own calls do, set in
            # the thread itself rather than left to the one it is started from
            self._hub = SignalHub(self._lock, self._answer, self._let_go, _tell_failed,
                                  start=set_learner_numerics)  # fmt: skip
        return self._hub

    def _answer(self, key: str) -> None:
        """One update through exchange ``key``, as its request says; the reply written."""
        ex = self._exchanges[key]
        has_grads, n_obs, ask = (int(v) for v in ex.request)
        ex.reply[:] = self.push_exchange(key, bool(has_grads), n_obs, ask)

    def _let_go(self, key: str) -> None:
        """Forget exchange ``key`` (its FIFOs are the hub's to close, just after)."""
        self._exchanges.pop(key, None)
        self._turns.pop(key, None)
        self._exchange_of = {w: k for w, k in self._exchange_of.items() if k != key}

    @_locked
    def push_exchange(
        self, key: str, has_grads: bool, n_obs: int, reserve: int
    ) -> tuple[int, int, int]:
        """:meth:`push_flat` through the exchange buffers attached as ``key``: the
        gradients (if ``has_grads``) and the rollout's ``n_obs`` observations read from
        them, the new weights written to their weight buffers in turn. Returns ``(buffer,
        first, count)``: the weight buffer that holds them, and the steps as
        :meth:`reserve`."""
        ex = self._exchanges[key]
        obs = ex.obs[: n_obs * self.obs_size].reshape(n_obs, self.obs_size)
        self._apply_flat(ex.grads if has_grads else None, obs)
        turn = self._turns[key]
        self._turns[key] = 1 - turn
        self._write_weights(ex.params[turn], ex.buffers[turn])
        ex.done[0] += 1
        return turn, *self.reserve(reserve)

    def exchange_sizes(self) -> ExchangeSizes:
        """What a worker's exchange file must hold room for."""
        return ExchangeSizes.of(self.models.actor, self.models.critic, self.t_max)

    def _apply_flat(self, grads: np.ndarray | None, obs: np.ndarray) -> None:
        actor_grads = critic_grads = None
        if grads is not None:
            flat = torch.from_numpy(grads)
            actor_grads, critic_grads = flat[: self._n_actor], flat[self._n_actor :]
        self.apply(actor_grads, critic_grads, torch.from_numpy(obs))

    @_locked
    def flat_weights(self) -> FlatWeights:
        """Every parameter of both networks in one float32 array, every buffer (the
        observation statistics) in one float64 array."""
        sizes = self.exchange_sizes()
        weights = (np.empty(sizes.n_params, dtype=np.float32),
                   np.empty(sizes.n_buffers, dtype=np.float64))  # fmt: skip
        self._write_weights(*weights)
        return weights

    @torch.no_grad()
    def _write_weights(self, params_out: np.ndarray, buffers_out: np.ndarray) -> None:
        """Both networks' parameters and buffers into the flat arrays given."""
        params, buffers = torch.from_numpy(params_out), torch.from_numpy(buffers_out)
        i = j = 0
        for net_params, net_buffers in self._nets:
            size = sum(p.numel() for p in net_params)
            params[i : i + size].copy_(flat_copy(net_params))
            i += size
            for b in net_buffers:
                buffers[j : j + b.numel()].copy_(b.reshape(-1))
                j += b.numel()

    @_locked
    def finite(self) -> bool:
        """Whether every weight is finite."""
        return all_finite(self.models.actor) and all_finite(self.models.critic)

    @_locked
    def state(self) -> dict[str, Any]:
        """Copies of the networks' and optimizers' state (for checkpoints and evaluations)."""
        return models_state(self.models)


def _tell_failed(key: str, exc: Exception) -> None:
    """An update through an exchange failed: a bug, not the worker's doing; its log says."""
    try:
        print(f"parameter server: update from {key} failed: {exc!r}", file=sys.stderr,
              flush=True)  # fmt: skip
    except (OSError, ValueError):  # no stderr to tell it on: the worker's error says it
        pass


def _set_grads(net: torch.nn.Module, grads: Grads) -> None:
    """Copy ``grads`` (per parameter, or one flat tensor) into ``net``'s own ``.grad``."""
    params = list(net.parameters())
    if isinstance(grads, torch.Tensor):
        target = flat_grads(net)
        if target is not None:
            target.copy_(grads)
            return
        sizes = [p.numel() for p in params]
        grads = [g.view_as(p) for g, p in zip(torch.split(grads, sizes), params, strict=True)]
    elif all(g is not None for g in grads) and flat_grads(net) is not None:
        for p, g in zip(params, grads, strict=True):  # into the flat gradient's views, so
            cast(torch.Tensor, p.grad).copy_(cast(torch.Tensor, g))  # the step is one pass
        return
    for p, g in zip(params, grads, strict=True):
        p.grad = None if g is None else g.detach().clone()


def flatten_grads(
    actor: torch.nn.Module, critic: torch.nn.Module, out: np.ndarray | None = None
) -> np.ndarray:
    """Both networks' gradients in one float32 array (zeros where a parameter has none):
    written into ``out`` if given (an exchange buffer), else into a new array."""
    nets = (actor, critic)
    if out is None:
        out = np.empty(sum(p.numel() for net in nets for p in net.parameters()), np.float32)
    target, start = torch.from_numpy(out), 0
    for net in nets:
        flat = flat_copy([p.grad if p.grad is not None else torch.zeros_like(p)
                          for p in net.parameters()])  # fmt: skip
        target[start : start + flat.numel()].copy_(flat)
        start += flat.numel()
    return out


@torch.no_grad()
def load_flat(actor: torch.nn.Module, critic: torch.nn.Module, weights: FlatWeights) -> None:
    """Copy :data:`FlatWeights` into the networks in place (views of them stay valid)."""
    params, buffers = (torch.from_numpy(w) for w in weights)
    i = 0
    for net in (actor, critic):
        net_params = list(net.parameters())
        size = sum(p.numel() for p in net_params)
        flat = flat_view(net_params)
        if flat is not None:
            flat.copy_(params[i : i + size])
        else:
            for p, chunk in zip(
                net_params,
                torch.split(params[i : i + size], [p.numel() for p in net_params]),
                strict=True,
            ):
                p.copy_(chunk.view_as(p))
        i += size
    j = 0
    for net in (actor, critic):
        for b in net.buffers():
            b.copy_(buffers[j : j + b.numel()].view_as(b).to(b.dtype))
            j += b.numel()
