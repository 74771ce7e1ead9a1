"""graspseg's HTTP layer: routes, schemas, settings and errors only; the work is in ``model``."""
