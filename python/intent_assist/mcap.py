"""MCAP logs: :func:`inspect` a file, :func:`replay` it through the online
recogniser and the arbiter (the library behind ``intent inspect`` and
``intent replay``; channels and conventions in docs/mcap.md).

    from intent_assist import mcap
    summary = mcap.replay("trial.mcap")      # built-in model, scene from the log
    summary["accuracy"], summary["decision"]
"""

from ._intent import mcap_inspect as inspect
from ._intent import mcap_replay as replay

__all__ = ["inspect", "replay"]
