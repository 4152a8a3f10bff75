"""Real people's recordings for ``intent``: importers that turn public
mouse-tracking data sets into the files a lab would bring (CSV recordings
in s and m, scene files, interval label files, an index), and a benchmark
of the HMM recogniser against a general-purpose reference classifier on
them (``python -m intent_assist.people bench``).

- :func:`import_mousetrap`: Kieslich & Henninger (2017), 60 people ×
  19 two-choice reaches (GPL-3 data). Subjects 1–30 are for tuning,
  31–60 for evaluation: nothing may be tuned on 31–60.
- :func:`import_gofitts`: one person's 81 GoFitts aiming trials (MIT),
  the port of ``tests/gofitts.rs``.

The importers need numpy only. Command line::

    python -m intent_assist.people import mousetrap SRC OUT [--subjects 1-30]
    python -m intent_assist.people import gofitts SRC OUT
    python -m intent_assist.people bench --data DIR --out OUT [--subjects 1-30]
"""

from .gofitts import import_gofitts
from .mousetrap import import_mousetrap

__all__ = ["import_gofitts", "import_mousetrap"]
