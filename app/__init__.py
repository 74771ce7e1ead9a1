"""graspseg's HTTP layer: routes, schemas, settings and errors only; the work is in ``model``."""

import model  # noqa: F401  (first, before torch: it sets how OpenMP's threads wait, see model/__init__.py)
