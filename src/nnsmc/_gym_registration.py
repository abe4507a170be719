"""`nnsmc/ArmPayload-v0` in Gymnasium's registry, put there by `import nnsmc` when Gymnasium is
installed (Gymnasium 1.x has no plug-in entry points: a package registers its environments when it is
imported). The entry point is a string, so nnsmc.envs is imported only when the environment is made."""

from __future__ import annotations

import importlib.util

ENV_ID = "nnsmc/ArmPayload-v0"
ENTRY_POINT = "nnsmc.envs:ArmPayloadEnv"


def register_env() -> bool:
    """Register ENV_ID unless Gymnasium is missing or has it already; True when it is registered."""
    if importlib.util.find_spec("gymnasium") is None:
        return False
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT)
    return True
