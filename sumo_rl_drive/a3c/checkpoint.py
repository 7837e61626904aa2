"""Checkpoints of the A3C learner (``out_dir/checkpoint.pt``) and the evaluation policy.

A checkpoint holds only tensors and primitive containers, so it loads with
``torch.load(weights_only=True)``:

- ``format``: :data:`FORMAT`; ``agent``: the :class:`AgentConfig` as a dict;
  ``obs_size``, ``action_size``: the env's sizes;
- ``actor``, ``critic``: state dicts; ``actor_optimizer``, ``critic_optimizer``: the
  SharedRMSprop states;
- ``progress``: ``global_step``, ``episodes``, ``collisions``, ``sim_time_s`` [s],
  ``wall_time_s`` [s] (cumulative over all sessions of the run);
- ``weights_sha256``: digest of the actor's and critic's tensors (:func:`weights_digest`),
  checked on reading (older files have none);
- ``rng``: ``seed`` and ``worker_launches`` (processes started per worker slot). Worker
  seeds are derived from (seed, slot, launch), so a resumed run continues with fresh
  streams instead of replaying the first ones.

Files are written atomically (temp file in the same directory, fsync, ``os.replace``) and
never with non-finite weights, so the last good checkpoint survives a diverged run.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from sumo_rl_drive.a3c.config import AgentConfig, agent_from_dict
from sumo_rl_drive.a3c.networks import Actor, build_models
from sumo_rl_drive.a3c.shared_models import SharedModels, build_shared_models
from sumo_rl_drive.atomic import atomic_open
from sumo_rl_drive.env.settings import ActionFrame
from sumo_rl_drive.errors import CheckpointError, ConfigError, TrainingError

FORMAT = "sumo_rl_drive.a3c.checkpoint/1"
DIGEST_KEY = "weights_sha256"  # optional: checkpoints written before it have none
_KEYS = (
    "format",
    "agent",
    "obs_size",
    "action_size",
    "actor",
    "critic",
    "actor_optimizer",
    "critic_optimizer",
    "progress",
    "rng",
)


@dataclass(frozen=True)
class Progress:
    """Run counters saved with the weights."""

    global_step: int = 0
    episodes: int = 0
    collisions: int = 0
    sim_time_s: float = 0.0  # cumulative simulated time [s]
    wall_time_s: float = 0.0  # cumulative wall time [s]


@dataclass(frozen=True)
class Checkpoint:
    """A validated checkpoint file's content."""

    agent: AgentConfig
    obs_size: int
    action_size: int
    progress: Progress
    seed: int
    worker_launches: tuple[int, ...]
    payload: dict[str, Any]
    path: Path = Path("<checkpoint>")  # the file it was read from

    @property
    def action_frame(self) -> ActionFrame:
        """The env's action frame the policy was trained in (an env setting)."""
        return self.agent.action_frame


def all_finite(module: torch.nn.Module) -> bool:
    """True when every parameter of ``module`` is finite (no NaN, no inf).

    Each parameter is copied first: ``torch.isfinite`` on shared memory that another
    process is updating reports false non-finite values (measured: a few per thousand
    checks with two Hogwild writers, none on a private copy).
    """
    return all(bool(torch.isfinite(p.detach().clone()).all()) for p in module.parameters())


def save_checkpoint(
    path: Path,
    shared: SharedModels,
    agent: AgentConfig,
    obs_size: int,
    action_size: int,
    progress: Progress,
    seed: int,
    worker_launches: tuple[int, ...],
) -> None:
    """Snapshot the shared networks and optimizers into ``path`` atomically.

    Raises:
        TrainingError: the weights are not finite; nothing is written.
    """
    payload = checkpoint_payload(
        shared, agent, obs_size, action_size, progress, seed, worker_launches
    )
    if payload is None:
        raise TrainingError(f"refusing to save non-finite weights to {path}")
    write_payload(path, payload)


def checkpoint_payload(
    shared: SharedModels,
    agent: AgentConfig,
    obs_size: int,
    action_size: int,
    progress: Progress,
    seed: int,
    worker_launches: tuple[int, ...],
) -> dict[str, Any] | None:
    """What :func:`save_checkpoint` writes: copies of the shared networks and optimizer
    statistics now, sealed with their digest; ``None`` if the weights are not finite."""
    state = models_state(shared)
    weights = (*state["actor"].values(), *state["critic"].values())
    if not all(bool(torch.isfinite(t).all()) for t in weights):
        return None
    payload = {
        "format": FORMAT,
        "agent": agent.model_dump(mode="json"),
        "obs_size": obs_size,
        "action_size": action_size,
        **state,
        "progress": dict(vars(progress)),
        "rng": {"seed": seed, "worker_launches": list(worker_launches)},
    }
    seal(payload)
    return payload


def fresh_checkpoint(agent: AgentConfig, obs_size: int, action_size: int, seed: int) -> Checkpoint:
    """What a new run of ``agent`` starts from, as a checkpoint: the networks initialised
    from ``seed``, fresh optimizer statistics, step 0 (never written to a file)."""
    shared = build_shared_models(agent, obs_size, action_size, seed)
    payload = checkpoint_payload(shared, agent, obs_size, action_size, Progress(), seed, ())
    assert payload is not None  # fresh weights are finite
    return Checkpoint(agent, obs_size, action_size, Progress(), seed, (), payload, Path("<fresh>"))


def models_state(shared: SharedModels) -> dict[str, Any]:
    """Copies of the networks' and optimizers' state dicts: a checkpoint's ``actor``,
    ``critic``, ``actor_optimizer`` and ``critic_optimizer``."""
    return {
        "actor": _clone(shared.actor.state_dict()),
        "critic": _clone(shared.critic.state_dict()),
        "actor_optimizer": _clone(shared.actor_opt.state_dict()),
        "critic_optimizer": _clone(shared.critic_opt.state_dict()),
    }


def load_models_state(shared: SharedModels, state: dict[str, Any]) -> None:
    """Copy :func:`models_state`'s entries (or a checkpoint payload's) into ``shared``, in
    place (shared-memory tensors stay where they are)."""
    shared.actor.load_state_dict(state["actor"])
    shared.critic.load_state_dict(state["critic"])
    shared.actor_opt.load_state_dict(state["actor_optimizer"])
    shared.critic_opt.load_state_dict(state["critic_optimizer"])


def write_payload(path: Path, payload: dict[str, Any]) -> None:
    """Write a checkpoint payload to ``path`` atomically (temp file, fsync, rename)."""
    with atomic_open(path) as f:
        torch.save(payload, f)
    _fsync_dir(path.parent)


def weights_digest(payload: dict[str, Any]) -> str:
    """SHA-256 over the actor's and critic's tensors (names, dtypes, shapes and bytes)."""
    h = hashlib.sha256()
    for net in ("actor", "critic"):
        for name, t in sorted(payload[net].items()):
            h.update(f"{net}.{name}:{t.dtype}:{tuple(t.shape)}".encode())
            h.update(t.detach().contiguous().numpy().tobytes())
    return h.hexdigest()


def seal(payload: dict[str, Any]) -> None:
    """Store the digest of ``payload``'s weights in it (``read_checkpoint`` checks it); call
    after the last change to the weights, before saving."""
    payload[DIGEST_KEY] = weights_digest(payload)


def _clone(obj: Any) -> Any:
    if isinstance(obj, torch.Tensor):
        return obj.detach().clone()
    if isinstance(obj, dict):
        return {k: _clone(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clone(v) for v in obj]
    return obj


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # e.g. not supported on this platform
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def read_checkpoint(path: str | Path) -> Checkpoint:
    """Load and validate ``path`` (``weights_only=True``).

    Raises:
        CheckpointError: missing, corrupt, or not shaped like an A3C checkpoint (one line).
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no checkpoint file")
    try:
        with warnings.catch_warnings():  # torch warns about other files' pickle protocols
            warnings.simplefilter("ignore", UserWarning)
            payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise CheckpointError(f"{path}: not a readable checkpoint ({_first_line(exc)})") from exc
    if not isinstance(payload, dict):
        raise CheckpointError(f"{path}: expected a dict, got {type(payload).__name__}")
    missing = [k for k in _KEYS if k not in payload]
    if missing:
        raise CheckpointError(f"{path}: missing keys {missing}")
    if payload["format"] != FORMAT:
        raise CheckpointError(f"{path}: format {payload['format']!r}, expected {FORMAT!r}")
    try:
        agent = agent_from_dict(payload["agent"], source=f"{path} [agent]")
    except ConfigError as exc:
        raise CheckpointError(str(exc)) from exc
    try:
        obs_size, action_size = int(payload["obs_size"]), int(payload["action_size"])
        prog = payload["progress"]
        progress = Progress(
            int(prog["global_step"]),
            int(prog["episodes"]),
            int(prog["collisions"]),
            float(prog["sim_time_s"]),
            float(prog["wall_time_s"]),
        )
        seed = int(payload["rng"]["seed"])
        launches = tuple(int(n) for n in payload["rng"]["worker_launches"])
        for key in ("actor", "critic"):
            if not isinstance(payload[key], dict) or not all(
                isinstance(t, torch.Tensor) for t in payload[key].values()
            ):
                raise TypeError(f"'{key}' is not a state dict")
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"{path}: malformed content ({_first_line(exc)})") from exc
    for key in ("actor", "critic"):
        bad = [n for n, t in payload[key].items() if not bool(torch.isfinite(t).all())]
        if bad:
            raise CheckpointError(f"{path}: non-finite weights in {key} {', '.join(bad)}")
    if DIGEST_KEY in payload and payload[DIGEST_KEY] != weights_digest(payload):
        raise CheckpointError(f"{path}: the weights do not match their digest (corrupt file)")
    return Checkpoint(agent, obs_size, action_size, progress, seed, launches, payload, path)


def restore_shared(ckpt: Checkpoint, shared: SharedModels, where: str = "checkpoint") -> None:
    """Copy the checkpoint's weights and optimizer statistics into ``shared`` (in place).

    Raises:
        CheckpointError: the saved tensors do not fit these networks.
    """
    try:
        load_models_state(shared, ckpt.payload)
    except (RuntimeError, ValueError, KeyError, TypeError) as exc:
        raise CheckpointError(
            f"{where}: saved weights do not fit the model ({_first_line(exc)})"
        ) from exc


def _first_line(exc: BaseException) -> str:
    """The most telling single line of an exception (state-dict errors put it second).

    Of torch's "Weights only load failed" only the unpickler's reason: its advice to load
    with ``weights_only=False`` (which runs arbitrary code) is not for our users.
    """
    import re

    text = re.sub(r"\x1b\[[0-9;]*m", "", str(exc))  # torch's bold
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    if not lines:
        return type(exc).__name__
    if lines[0].startswith("Error(s) in loading state_dict") and len(lines) > 1:
        return lines[1]
    if lines[0].startswith("Weights only load failed"):
        marker = "WeightsUnpickler error:"
        for k, line in enumerate(lines):
            if marker in line:
                reason = line.split(marker, 1)[1].strip() or "".join(lines[k + 1 : k + 2])
                return f"not plain tensors: {reason.split('. ')[0].rstrip('.')}"
        return "not plain tensors"
    if lines[0].startswith("PytorchStreamReader failed"):  # then a paragraph of guesses
        return lines[0].split(". ")[0]
    return lines[0]


class PolicyActor:
    """A trained actor for evaluation. ``act`` maps observations to actions in [-1, 1]."""

    def __init__(self, actor: Actor, seed: int = 0) -> None:
        self.actor = actor.eval()
        self._noise = torch.Generator().manual_seed(seed)

    @property
    def obs_size(self) -> int:
        return self.actor.obs_size

    @property
    def action_size(self) -> int:
        return self.actor.action_size

    @torch.no_grad()
    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Action(s) for ``obs`` of shape ``(obs_size,)`` or ``(N, obs_size)``.

        Returns float32 of shape ``(action_size,)`` or ``(N, action_size)``: the policy's
        mean if ``deterministic``, else a Gaussian sample, clipped to [-1, 1].
        """
        x = torch.as_tensor(np.asarray(obs), dtype=torch.float32)
        if x.shape[-1] != self.obs_size:
            raise ValueError(f"obs has {x.shape[-1]} features, the policy expects {self.obs_size}")
        mean, var = self.actor(x)
        action = (
            mean
            if deterministic
            else mean + var.sqrt() * torch.randn(mean.shape, generator=self._noise)
        )
        out: np.ndarray = action.clamp(-1.0, 1.0).numpy().astype(np.float32)
        return out


def load_policy(path: str | Path) -> tuple[PolicyActor, Checkpoint]:
    """The actor of a checkpoint (acting with the checkpoint's seed), and the checkpoint.

    Raises:
        CheckpointError: as :func:`read_checkpoint`, or the weights do not fit.
    """
    ckpt = read_checkpoint(path)
    actor, _ = build_models(ckpt.obs_size, ckpt.action_size, ckpt.agent)
    try:
        actor.load_state_dict(ckpt.payload["actor"])
    except RuntimeError as exc:
        raise CheckpointError(f"{path}: actor weights do not fit ({_first_line(exc)})") from exc
    return PolicyActor(actor, seed=ckpt.seed), ckpt
