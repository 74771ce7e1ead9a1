"""graspseg's model side: geometry, IO, data, network, training, evaluation, export.

Nothing here imports from ``app``: the HTTP layer depends on this package, never the reverse.

The batch entry points (training, evaluation, the report) keep freed memory in the process and
the service does not: see ``model/allocator.py`` for the measured reasons.
"""

import os

# OpenMP's worker threads spin for a while after every parallel region by default. The k-NN
# selection (model/network/topk.py) runs half its rows on a plain thread between two torch ops,
# and a spinning OpenMP worker holds the very core that thread needs, so on two cores the split
# bought nothing until the workers were told to wait passively (bench/performance.py times both).
# libgomp reads the setting once, when torch loads, so it is set here, before any module of this
# package imports torch; a value already in the environment wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
