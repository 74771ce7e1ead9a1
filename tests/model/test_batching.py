import threading

import pytest
import torch

from model.batching import MicroBatcher


class Recorder(torch.nn.Module):
    """A stand-in network that remembers its batch sizes: scores = points summed, per point."""

    def __init__(self) -> None:
        super().__init__()
        self.sizes: list[int] = []
        self.gate = threading.Event()

    def forward(self, pts, cls, nbr):
        self.sizes.append(pts.shape[0])
        self.gate.wait(5)
        if (cls == 9).any():
            raise RuntimeError("class 9 does not exist")
        return (pts.sum(1, keepdim=True) + cls.view(-1, 1, 1)).expand(-1, 12, -1)


def test_concurrent_calls_share_a_batch_and_get_their_own_rows():
    net = Recorder()
    batcher = MicroBatcher(net, max_batch=8, max_wait_ms=0)
    results: dict[int, torch.Tensor] = {}

    def call(i: int) -> None:
        results[i] = batcher(torch.full((1, 3, 5), float(i)), torch.tensor([i]), torch.zeros(1, 5, 2, dtype=torch.long))

    threads = [threading.Thread(target=call, args=(i,)) for i in range(6)]
    threads[0].start()
    while not net.sizes:  # the first forward is running; the other five queue behind it
        pass
    for t in threads[1:]:
        t.start()
    while batcher._queue.qsize() < 5:
        pass
    net.gate.set()
    for t in threads:
        t.join(5)
    assert net.sizes == [1, 5]
    for i in range(6):
        assert results[i].shape == (1, 12, 5) and float(results[i][0, 0, 0]) == 3 * i + i
    batcher.close()


def test_a_lone_call_does_not_wait_and_errors_reach_the_caller():
    net = Recorder()
    net.gate.set()
    batcher = MicroBatcher(net, max_batch=4, max_wait_ms=0)
    out = batcher(torch.ones(1, 3, 4), torch.tensor([1]), torch.zeros(1, 4, 2, dtype=torch.long))
    assert net.sizes == [1] and out.shape == (1, 12, 4)
    with pytest.raises(RuntimeError, match="class 9"):
        batcher(torch.ones(1, 3, 4), torch.tensor([9]), torch.zeros(1, 4, 2, dtype=torch.long))
    assert batcher(torch.ones(1, 3, 4), torch.tensor([2]), torch.zeros(1, 4, 2, dtype=torch.long)).shape == (1, 12, 4)
    batcher.close()
    with pytest.raises(ValueError):
        MicroBatcher(net, max_batch=0)


def test_a_caller_with_several_clouds_gets_all_of_its_rows_back():
    net = Recorder()
    batcher = MicroBatcher(net, max_batch=4, max_wait_ms=0)
    results: dict[int, torch.Tensor] = {}

    def call(i: int, clouds: int) -> None:
        pts = torch.full((clouds, 3, 5), float(i))
        results[i] = batcher(pts, torch.full((clouds,), i), torch.zeros(clouds, 5, 2, dtype=torch.long))

    first = threading.Thread(target=call, args=(0, 1))
    first.start()
    while not net.sizes:
        pass
    others = [threading.Thread(target=call, args=(1, 6)), threading.Thread(target=call, args=(2, 1))]
    for t in others:
        t.start()
    while batcher._queue.qsize() < 2:
        pass
    net.gate.set()
    for t in [first, *others]:
        t.join(5)
    assert net.sizes == [1, 7]
    assert results[1].shape == (6, 12, 5) and results[2].shape == (1, 12, 5)
    assert (results[1][:, 0, 0] == 3 * 1 + 1).all() and float(results[2][0, 0, 0]) == 3 * 2 + 2
    batcher.close()
