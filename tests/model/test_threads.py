import threading

import pytest
import torch

from model.threads import SharedCores


class Probe(torch.nn.Module):
    """A stand-in network that records the intra-op threads each forward ran with, and can be
    held inside its forward so that calls overlap."""

    def __init__(self) -> None:
        super().__init__()
        self.threads: list[int] = []
        self.inside = threading.Semaphore(0)
        self.release = threading.Event()

    def forward(self, pts, cls, nbr):
        self.threads.append(torch.get_num_threads())
        self.inside.release()
        self.release.wait(5)
        return pts * 2


def call(shared: SharedCores, out: list) -> None:
    out.append(shared(torch.ones(1, 3, 4), torch.zeros(1, dtype=torch.long), torch.zeros(1, 4, 2, dtype=torch.long)))


def test_a_lone_forward_gets_every_core_and_two_at_once_one_each():
    probe = Probe()
    shared = SharedCores(probe, cores=2)
    probe.release.set()
    out: list = []
    worker = threading.Thread(target=call, args=(shared, out))
    worker.start()
    worker.join()
    assert probe.threads == [2] and torch.equal(out[0], torch.full((1, 3, 4), 2.0))
    assert probe.inside.acquire(timeout=5)

    probe.threads.clear()
    probe.release.clear()
    first = threading.Thread(target=call, args=(shared, out))
    first.start()
    assert probe.inside.acquire(timeout=5)  # the first forward is running, and held
    second = threading.Thread(target=call, args=(shared, out))
    second.start()
    assert probe.inside.acquire(timeout=5)
    probe.release.set()
    first.join()
    second.join()
    assert probe.threads == [2, 1] and shared.running == 0


def test_needs_a_core():
    with pytest.raises(ValueError):
        SharedCores(Probe(), cores=0)
