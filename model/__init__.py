"""graspseg's model side: geometry, IO, data, network, training, evaluation, export.

Nothing here imports from ``app``: the HTTP layer depends on this package, never the reverse.
"""
