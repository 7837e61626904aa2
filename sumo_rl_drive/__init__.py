"""sumo-rl-drive: RL for highway cruising on SUMO with a process-oriented reward.

Importing the package registers the Gymnasium env ``sumo_rl_drive/HighwayCruise-v0``;
SUMO itself is imported only when an env starts its simulation.
"""

from __future__ import annotations

import gymnasium

__version__ = "0.1.0"

ENV_ID = "sumo_rl_drive/HighwayCruise-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="sumo_rl_drive.env.highway:HighwayCruiseEnv")
