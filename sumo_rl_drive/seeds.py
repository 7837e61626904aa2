"""The one seed range of the package, checked wherever a seed is taken.

SUMO takes a 32-bit signed seed and an env derives one per explicit seed, so every seed a
user gives (scenario files, ``--seed`` of every command, and the last seed a command
derives from it, such as ``evaluate``'s ``seed + episodes - 1``) must lie in
``[0, MAX_SEED]``.
"""

from __future__ import annotations

from sumo_rl_drive.errors import ConfigError

MAX_SEED = 2**31 - 1


def check_seed(seed: object, what: str, last: int | None = None) -> int:
    """``seed`` as an int if it (and ``last``, the highest seed derived from it) lies in
    ``[0, MAX_SEED]``; else a :class:`ConfigError` naming ``what``."""
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ConfigError(f"{what}: a seed must be an integer in [0, {MAX_SEED}], got {seed!r}")
    if not 0 <= seed <= MAX_SEED:
        raise ConfigError(f"{what}: seed {seed} is outside [0, {MAX_SEED}]")
    if last is not None and last > MAX_SEED:
        raise ConfigError(
            f"{what}: seed {seed} leads to seed {last}, outside [0, {MAX_SEED}]; "
            f"choose a seed <= {MAX_SEED - (last - seed)}"
        )
    return seed
