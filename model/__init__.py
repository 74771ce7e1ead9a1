"""graspseg's model side: geometry, IO, data, network, training, evaluation, export.

Nothing here imports from ``app``: the HTTP layer depends on this package, never the reverse.
"""

from model.allocator import keep_freed_memory

# before any tensor is made: see model/allocator.py for the measured reason
KEPT_FREED_MEMORY = keep_freed_memory()
