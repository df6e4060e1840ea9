"""`stillwave batch`: many photos -> a scene folder each, on local worker processes or a Ray cluster.

    import stillwave
    stillwave.batch(["shoot/", "extra.jpg"], "loops")     # the module is callable: stillwave.batch.batch
    from stillwave.batch import BatchSettings             # workers, threads, ray, retries, ...

run.py drives it (names, resume, records, gallery), task.py is one photo as a worker runs it,
local.py the local worker processes, ray_pool.py the Ray tasks, report.py batch.json and
batch.csv, gallery.py OUT/index.html. docs/BATCH.md says how to use it and what it costs.
"""

from __future__ import annotations

import sys
import types

from .._lazy import lazy_exports

# lazy, like the package's façade: a worker process imports this package for its task function
# (task.py, local.py) before its thread limits are set, and numba must not be imported by then
_EXPORTS = {
    "batch": ".run",
    "BatchOutput": ".run",
    "find_photos": ".run",
    "scene_names": ".run",
    "IMAGE_SUFFIXES": ".run",
    "BatchSettings": ".settings",
    "ANIMATE_FIELDS": ".settings",
}
__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)


class _CallableModule(types.ModuleType):
    """``stillwave.batch(...)`` calls :func:`batch` whether ``stillwave.batch`` names this package
    (once it is imported) or the function (the façade's lazy export)."""

    def __call__(self, *args, **kwargs):
        return self.batch(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
