"""The networks shipped with the library, one per gait of Table I.

They live in ``models/networks/<gait>.json`` (plain JSON, never pickle),
trained by RTRL from a random initialisation by ``scripts/train_gaits.py``,
with the moduli of their Floquet multipliers.
"""

from __future__ import annotations

from pathlib import Path

from cpg_drake.cpg.gaits import GetGait
from cpg_drake.cpg.construction import ConstructNetwork
from cpg_drake.cpg.network import RecurrentNetwork
from cpg_drake.resources import ModelsDir

NETWORK_KINDS = ("trained", "constructed", "appendix_b")


def NetworkPath(gait: str) -> Path:
    """models/networks/<gait>.json."""
    return ModelsDir() / "networks" / f"{GetGait(gait).name}.json"


def LoadGaitNetwork(gait: str, kind: str = "trained",
                    period: float = 1.0) -> RecurrentNetwork:
    """The network for ``gait``.

    Args:
        kind: "trained" (shipped RTRL network), "constructed" (built from
            the gait's phases, no training) or "appendix_b" (the paper's
            published W; it runs its own four-beat rhythm, so it needs the
            phase regulation to follow a gait).
        period: Only used by "constructed".
    """
    GetGait(gait)
    if kind == "trained":
        return RecurrentNetwork.Load(NetworkPath(gait))
    if kind == "constructed":
        return ConstructNetwork(gait, period)
    if kind == "appendix_b":
        from cpg_drake.cpg.network import AppendixBPreset
        return AppendixBPreset().Network()
    raise ValueError(f"Unknown network kind {kind!r}; use one of "
                     f"{NETWORK_KINDS}")
