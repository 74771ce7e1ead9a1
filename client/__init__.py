"""A Python client for the graspseg service: ``GraspsegClient`` and the ``graspseg-client`` command.

It depends on httpx only, never on ``model`` or ``app``, so a robot's software can install it
without torch: ``pip install 'graspseg[client]'``.
"""

from client.api import GraspsegClient, GraspsegError

__all__ = ["GraspsegClient", "GraspsegError"]
