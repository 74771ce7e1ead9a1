"""graspseg's model side: geometry, IO, data, network, training, evaluation, export.

Nothing here imports from ``app``: the HTTP layer depends on this package, never the reverse.

The batch entry points (training, evaluation, the report) keep freed memory in the process and
the service does not: see ``model/allocator.py`` for the measured reasons.
"""
