"""The live ROS 2 loop of ``intent live`` from Python.

The session (pose subscription, recogniser on the 100 Hz grid of the header
stamps, arbiter on every pose, watchdog, final zero force) runs on a Rust
thread that never holds the GIL; Python only starts and stops it::

    from intent_assist.live import Live

    with Live(pose_topic="/phantom/pose", force_topic="/phantom/force_feedback") as live:
        ...                      # Python is free to do other work here
    print(live.report)           # poses, forces, latency percentiles (µs)

The loop is in the wheel only when it was built with the feature ``live``
(a default wheel has no DDS)::

    MATURIN_PEP517_ARGS="--features live" pip install .

DDS talks on 127.0.0.1 only unless ``networks=[...]`` names other local
addresses. Options are those of ``intent live`` (README: "Live with a
Geomagic Touch"); lengths in the driver's unit (``units``), forces in N.
"""

from __future__ import annotations

from typing import Any, Dict, Optional

from . import _intent

if not _intent.HAS_LIVE:
    raise ImportError(
        "intent_assist.live: this wheel was built without the ROS 2 loop; "
        'rebuild it with MATURIN_PEP517_ARGS="--features live" pip install .'
    )
LiveSession = _intent.LiveSession

__all__ = ["Live", "LiveSession"]


class Live:
    """Starts ``LiveSession(model, scene, **options)`` on ``start()`` (or on
    entering a ``with`` block) and stops it, with a final zero force, on
    ``stop()`` (or on leaving the block)."""

    def __init__(self, model: Any = None, scene: Any = None, **options: Any) -> None:
        self._args = (model, scene)
        self._options = options
        self._session: Optional[LiveSession] = None
        self.report: Optional[Dict[str, Any]] = None

    def start(self) -> "Live":
        """Starts the session thread; returns self."""
        if self._session is not None:
            raise RuntimeError("the session is already running")
        self._session = LiveSession(*self._args, **self._options)
        return self

    @property
    def status(self) -> str:
        """What the session is doing ("waiting for ...", "matched; running")."""
        return "not started" if self._session is None else self._session.status

    @property
    def running(self) -> bool:
        """Whether the session thread is running."""
        return self._session is not None and self._session.running

    def stop(self) -> Dict[str, Any]:
        """Stops the session (final zero force) and returns its report."""
        if self._session is None:
            raise RuntimeError("the session is not running")
        session, self._session = self._session, None
        self.report = session.stop()
        return self.report

    def __enter__(self) -> "Live":
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        if self._session is not None:
            self.stop()
