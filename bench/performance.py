"""Performance benchmark: stage timings, the network against the textbook DGCNN, and HTTP load.

    python bench/performance.py [--repeats 20] [--out reports/performance.md]   (make bench)

Not a test: it needs a quiet machine and a few minutes. The HTTP part drives a real uvicorn
server on loopback with ``hey`` (Debian's package: ``apt-get install hey``) at concurrency 1,
4 and 16 for a fixed count of requests, once per server configuration, and reads the server's
peak memory (VmHWM) from /proc. Every figure is a median (and p95) over repeated runs after
warm-up, measured in this one run.
"""

from __future__ import annotations

import model as _package  # noqa: F401  (first, before torch, as in the service: OpenMP's wait policy, model/__init__.py)

# isort: split
import argparse
import contextlib
import copy
import csv
import io
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import httpx
import numpy as np
import torch

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from soak import free_port, rss_kb, start_server  # noqa: E402

import model.network.dgcnn as dgcnn  # noqa: E402
from app.schemas import segment_response  # noqa: E402
from model.classes import CLASSES, resolve_class  # noqa: E402
from model.data.generate import sample_shape  # noqa: E402
from model.geometry.neighbourhood import neighbourhood  # noqa: E402
from model.geometry.normalize import normalize_points, to_network_frame  # noqa: E402
from model.inference import Segmenter  # noqa: E402
from model.io.pointcloud import write_ply  # noqa: E402
from model.network.build import build_network  # noqa: E402
from model.network.dgcnn import class_part_scores  # noqa: E402
from model.network.edgeconv import knn, knn_scores, reference_knn  # noqa: E402
from model.network.layers import run_reference  # noqa: E402
from model.network.reference import reference_forward  # noqa: E402
from model.pipeline import segment_upload  # noqa: E402
from model.weights import DEFAULT_WEIGHTS, load_torchscript  # noqa: E402

SIZES = (2048, 20_000, 200_000)
LEVELS = ((1, 60), (4, 60), (16, 128))  # (concurrency, requests): hey sends requests // concurrency per worker
SERVER_CONFIGS = {  # the service's default first: the targets are read from it
    "default: 2 inferences at a time, cores shared": {"GRASPSEG_MAX_CONCURRENCY": "2", "GRASPSEG_BATCH_MAX": "1"},
    "1 inference at a time": {"GRASPSEG_MAX_CONCURRENCY": "1", "GRASPSEG_BATCH_MAX": "1"},
    "3 inferences at a time, cores shared": {"GRASPSEG_MAX_CONCURRENCY": "3", "GRASPSEG_BATCH_MAX": "1"},
    "2 at a time, micro-batching up to 2 (0 ms wait)": {"GRASPSEG_MAX_CONCURRENCY": "2", "GRASPSEG_BATCH_MAX": "2"},
}
IDENTICAL_CLASSES = ("mug", "knife", "bottle", "scissors")
DEFAULT_CONFIG = next(iter(SERVER_CONFIGS))


def timed_interleaved(fns: list, repeats: int, warmup: int = 3) -> list[tuple[float, float]]:
    """Median and p95 in ms of each function, called in turn round after round."""
    samples: list[list[float]] = [[] for _ in fns]
    for r in range(warmup + repeats):
        for i, fn in enumerate(fns):
            t = time.perf_counter()
            fn()
            if r >= warmup:
                samples[i].append(1000 * (time.perf_counter() - t))
    return [(float(np.median(s)), float(np.percentile(s, 95))) for s in samples]


def machine() -> str:
    info = torch.__config__.parallel_info().splitlines()
    libraries = [line.split(" (")[0].strip() for line in info if line.startswith(("OpenMP", "Intel(R) MKL-DNN"))]
    threads = ", ".join([f"{torch.get_num_threads()} intra-op threads", *libraries])
    cpuinfo = Path("/proc/cpuinfo").read_text().splitlines()
    cpu = next((line.split(":", 1)[1].strip() for line in cpuinfo if line.startswith("model name")), "?")
    system = f"{platform.system()} {platform.machine()}, Python {platform.python_version()}"
    return f"{os.cpu_count()} cores ({cpu}), {system}, torch {torch.__version__} ({threads})"


def bench_cloud(points: int, seed: int = 7, class_name: str = "mug") -> np.ndarray:
    """A generated object (a mug unless told) of ``points`` points: the request path's input."""
    return sample_shape(resolve_class(class_name).id, seed, count=points).points.astype(np.float32)


def network_inputs(cloud: np.ndarray, class_id: int, k: int, method: str) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    unit = to_network_frame(normalize_points(cloud)[0])
    nb = neighbourhood(unit, k, method)
    return torch.from_numpy(unit).T.unsqueeze(0).contiguous(), torch.tensor([class_id]), torch.from_numpy(nb.indices).unsqueeze(0)


def torch_topk_knn(x: torch.Tensor, k: int) -> torch.Tensor:
    """The network's k-NN with ``torch.topk`` for the selection, as 1.4.0 and earlier served it."""
    return knn_scores(x).topk(k, dim=-1).indices


@contextlib.contextmanager
def knn_selection(fn):
    """The eager network's feature-space k-NN swapped for ``fn`` while the block runs."""
    saved, dgcnn.knn = dgcnn.knn, fn
    try:
        yield
    finally:
        dgcnn.knn = saved


def forward_section(weights: Path, repeats: int) -> tuple[list[str], dict[str, float]]:
    """Shipped TorchScript against the textbook eager forward on the same weights and input."""
    scripted, card = load_torchscript(weights)
    eager = build_network({"k": card["k"], "architecture": card.get("architecture", "dgcnn")})
    program = torch.export.load(str(weights.with_suffix(".pt2")))
    eager.load_state_dict(program.state_dict)
    eager.eval()
    method = card["neighbourhood"]["method"]
    inputs = network_inputs(bench_cloud(card["points"]), resolve_class("mug").id, card["k"], method)
    with torch.no_grad():
        ref = reference_forward(eager, *inputs)
        torch.set_num_threads(1)
        ref_one_thread = reference_forward(eager, *inputs)
        torch.set_num_threads(2)
    with torch.inference_mode():
        fast, served = eager(*inputs), scripted(*inputs)
    exact = [
        (c.name, *float64_check(eager, scripted, network_inputs(bench_cloud(card["points"], class_name=c.name), c.id, card["k"], method)))
        for c in CLASSES
    ]

    def reference() -> None:
        with torch.no_grad():
            reference_forward(eager, *inputs)

    def run(fn):
        def call() -> None:
            with torch.inference_mode():
                fn(*inputs)

        return call

    def eager_torch_topk() -> None:
        with knn_selection(torch_topk_knn), torch.inference_mode():
            eager(*inputs)

    with knn_selection(torch_topk_knn), torch.inference_mode():
        topk_diff = float((eager(*inputs) - ref).abs().max())
    # Interleaved, so that the four see the same machine: its speed swings from minute to minute.
    (ref_med, ref_p95), (topk_med, topk_p95), (eager_med, eager_p95), (ts_med, ts_p95) = timed_interleaved(
        [reference, eager_torch_topk, run(eager), run(scripted)], repeats
    )
    torch.set_num_threads(1)  # what each of two forwards side by side gets (model.threads.SharedCores)
    (one_topk_med, one_topk_p95), (one_med, one_p95) = timed_interleaved([eager_torch_topk, run(scripted)], repeats)
    torch.set_num_threads(2)
    rows = [
        ("textbook eager reference (materialised edges, no_grad)", ref_med, ref_p95, 0.0),
        ("this repo's eager network, k-NN selected by `torch.topk` (as up to 1.4.0)", topk_med, topk_p95, topk_diff),
        ("this repo's eager network (inference_mode)", eager_med, eager_p95, float((fast - ref).abs().max())),
        ("shipped TorchScript (what the service runs)", ts_med, ts_p95, float((served - ref).abs().max())),
        ("eager, `torch.topk` k-NN, on 1 thread", one_topk_med, one_topk_p95, topk_diff),
        ("shipped TorchScript on 1 thread (two forwards side by side)", one_med, one_p95, float((served - ref).abs().max())),
    ]
    cls = inputs[1]
    same_labels = float((labels_of(served, cls) == labels_of(ref, cls)).float().mean())
    lines = [
        f"One {card['points']}-point mug, batch 1, {torch.get_num_threads()} threads, {repeats} interleaved rounds after 3 warm-ups; "
        f"weights `{weights.name}` sha256 `{card['sha256'][:16]}…`.",
        "",
        "| forward | median ms | p95 ms | speed-up vs reference | max abs score difference vs reference |",
        "|---|---|---|---|---|",
    ]
    lines += [f"| {name} | {med:.1f} | {p95:.1f} | {ref_med / med:.2f}x | {diff:.2e} |" for name, med, p95, diff in rows]
    lines += [
        "",
        "**Equality.** The whole-network difference is not arithmetic: each block rebuilds its k-NN graph in feature "
        "space, and float32 rounding decides near-ties between the k-th and (k+1)-th neighbour, so any change in the "
        "order of operations flips a few neighbours and moves the max-pooled global feature. The textbook reference "
        f"itself moves by **{float((ref_one_thread - ref).abs().max()):.2e}** between 1 and 2 threads on this input, "
        f"and the served network gives the same graspable / non-graspable label as the reference on "
        f"**{100 * same_labels:.2f}%** of the points. Block by block, on the same inputs and the same neighbour graph, "
        "the speed-ups change nothing beyond rounding:",
        "",
        "| block (same input, same graph) | max abs difference fast vs reference |",
        "|---|---|",
        *[f"| {name} | {diff:.2e} |" for name, diff in block_differences(eager, *inputs)],
        "",
        "**In float64**, where rounding no longer decides neighbour ties, the whole network (same weights and input, "
        "cast to double) matches the reference end to end, on one generated object of each class. In float32 either "
        "implementation can break a near-tie away from the exact answer (third and fourth columns):",
        "",
        "| object | fast vs reference, both float64 | served float32 vs float64 reference | float32 reference vs float64 "
        "reference | labels served = float32 reference |",
        "|---|---|---|---|---|",
        *[f"| {name} | {d64:.1e} | {served:.1e} | {ref32:.1e} | {100 * same:.2f}% |" for name, d64, served, ref32, same in exact],
    ]
    summary = {
        "reference_ms": ref_med,
        "forward_ms": ts_med,
        "forward_one_thread_ms": one_med,
        "speedup": ref_med / ts_med,
        "diff32": rows[3][3],
        "diff64": max(row[1] for row in exact),
        "served_exact": sum(row[2] < 1e-4 for row in exact),
        "reference_exact": sum(row[3] < 1e-4 for row in exact),
        "objects": len(exact),
        "same_labels": same_labels,
    }
    return lines, summary


def alternatives_section(weights: Path, repeats: int) -> list[str]:
    """What else was tried for the forward on this CPU, each timed beside what is served."""
    scripted, card = load_torchscript(weights)
    eager = build_network({"k": card["k"], "architecture": card.get("architecture", "dgcnn")})
    eager.load_state_dict(torch.export.load(str(weights.with_suffix(".pt2"))).state_dict)
    eager.eval()
    inputs = network_inputs(bench_cloud(card["points"]), resolve_class("mug").id, card["k"], card["neighbourhood"]["method"])
    lines = [
        "| tried | what is served, ms | the alternative, ms | max abs difference | kept? |",
        "|---|---|---|---|---|",
    ]

    def call(fn, *args):
        def run() -> None:
            with torch.inference_mode():
                fn(*args)

        return run

    with torch.inference_mode():
        served = scripted(*inputs)
    try:
        started = time.perf_counter()
        compiled = torch.compile(eager, dynamic=False)
        with torch.inference_mode():
            diff = float((compiled(*inputs) - served).abs().max())
        seconds = time.perf_counter() - started
        (ts_med, _), (c_med, _) = timed_interleaved([call(scripted, *inputs), call(compiled, *inputs)], repeats)
        verdict = "no: slower" if c_med >= ts_med else "no: a compiler in the image and a compile at start-up"
        lines.append(
            f"| `torch.compile` (inductor, fixed shape; compiled in {seconds:.0f} s), whole forward | {ts_med:.1f} | {c_med:.1f} | "
            f"{diff:.1e} | {verdict} |"
        )
    except Exception as exc:  # no C++ compiler, or inductor refuses the graph
        lines.append(f"| `torch.compile` (inductor), whole forward | | failed: {type(exc).__name__} | | no |")
    feats = torch.randn(1, 64, card["points"], generator=torch.Generator().manual_seed(0))
    for threads in (2, 1):
        torch.set_num_threads(threads)
        (op_med, _), (tk_med, _) = timed_interleaved([call(knn, feats, card["k"]), call(torch_topk_knn, feats, card["k"])], repeats)
        same = bool(torch.equal(knn(feats, card["k"]), torch_topk_knn(feats, card["k"])))
        lines.append(
            f"| one feature-space k-NN (64 channels) with `torch.topk`, {threads} thread{'s' * (threads > 1)} | {op_med:.1f} | "
            f"{tk_med:.1f} | {'same indices' if same else 'indices differ'} | no: the registered top-k is served |"
        )
    torch.set_num_threads(2)
    lift = eager.lift
    w, b = lift.folded()
    local = torch.randn(card["points"], w.shape[1], generator=torch.Generator().manual_seed(1))
    linear = torch.nn.Linear(w.shape[1], w.shape[0])
    with torch.no_grad():
        linear.weight.copy_(w)
        linear.bias.copy_(b.squeeze(1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # torch.ao.quantization is deprecated in favour of torchao
        quantised = torch.ao.quantization.quantize_dynamic(torch.nn.Sequential(linear), {torch.nn.Linear}, dtype=torch.qint8)
        with torch.inference_mode():
            exact = linear(local)
            rel = float((quantised(local) - exact).abs().max() / exact.abs().max())
        (f_med, _), (q_med, _) = timed_interleaved([call(linear, local), call(quantised, local)], repeats)
    lines.append(
        f"| dynamic int8 (fbgemm) for the 1024-d lift ({card['points']} x {w.shape[1]} -> {w.shape[0]}), the largest "
        f"per-point product | {f_med:.2f} | {q_med:.2f} | {rel:.1%} of the largest output | no: deprecated API, "
        "error a few per cent per layer, and the edge layers (64 channels) gain nothing |"
    )
    lw, lx = w.to(torch.bfloat16), local.t().contiguous().to(torch.bfloat16)
    (f_med, _), (h_med, _) = timed_interleaved([call(torch.matmul, w, local.t()), call(torch.matmul, lw, lx)], max(3, repeats // 5))
    lines.append(f"| bfloat16 for the same product | {f_med:.2f} | {h_med:.1f} | | no: this CPU has no bf16 arithmetic (AVX2 only) |")
    passive, spinning = wait_policy_forwards(weights, repeats)
    lines.append(
        f"| OpenMP's default wait (workers spin after each region) instead of `OMP_WAIT_POLICY=PASSIVE` (`model/__init__.py`), "
        f"whole forward, 2 threads | {passive:.1f} | {spinning:.1f} | | no: spinning workers hold the core the top-k's second half needs |"
    )
    lines += [
        "",
        "Each row times what is served and the alternative interleaved, after warm-ups, on the same input; the wait "
        "policy, which OpenMP reads once when torch loads, in fresh processes taking turns.",
    ]
    return lines


WAIT_POLICY_PROBE = """
import sys, time, torch  # torch first: OpenMP takes its wait policy from this environment, not from model/__init__.py
import numpy as np
sys.path.insert(0, {bench!r})
from performance import bench_cloud, network_inputs
from model.classes import resolve_class
from model.weights import load_torchscript
net, card = load_torchscript({weights!r})
inputs = network_inputs(bench_cloud(card["points"]), resolve_class("mug").id, card["k"], card["neighbourhood"]["method"])
torch.set_num_threads(2)
times = []
with torch.inference_mode():
    for i in range({repeats} + 3):
        t = time.perf_counter(); net(*inputs); times.append(time.perf_counter() - t)
print(1000 * float(np.median(times[3:])))
"""


def wait_policy_forwards(weights: Path, repeats: int, rounds: int = 3) -> tuple[float, float]:
    """Median forward ms with OpenMP waiting passively and with its default spinning, each in
    fresh processes (the policy is read once per process), taking turns ``rounds`` times."""
    code = WAIT_POLICY_PROBE.format(bench=str(ROOT / "bench"), weights=str(weights), repeats=repeats)
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    passive, spinning = [], []
    for _ in range(rounds):
        for policy, out in (({"OMP_WAIT_POLICY": "PASSIVE"}, passive), ({}, spinning)):
            done = subprocess.run([sys.executable, "-c", code], env={**env, **policy}, capture_output=True, text=True, check=True)
            out.append(float(done.stdout.strip().splitlines()[-1]))
    return float(np.median(passive)), float(np.median(spinning))


@torch.no_grad()
def float64_check(eager, scripted, inputs) -> tuple[float, float, float, float]:
    """(fast vs reference both in float64, served float32 vs float64 reference, float32 reference
    vs float64 reference, share of equal labels served vs float32 reference) on one input.

    Separates arithmetic from tie-breaking: if the speed-ups changed the arithmetic, the float64
    difference would show it; the float32 columns show which implementation's ties flipped.
    """
    eager64, scripted64 = copy.deepcopy(eager).double(), copy.deepcopy(scripted).double()
    inputs64 = (inputs[0].double(), inputs[1], inputs[2])
    ref64 = reference_forward(eager64, *inputs64)
    ref32, served32 = reference_forward(eager, *inputs), scripted(*inputs)
    fast64 = max(float((eager64(*inputs64) - ref64).abs().max()), float((scripted64(*inputs64) - ref64).abs().max()))
    same = float((labels_of(served32, inputs[1]) == labels_of(ref32, inputs[1])).float().mean())
    return fast64, float((served32.double() - ref64).abs().max()), float((ref32.double() - ref64).abs().max()), same


def labels_of(scores: torch.Tensor, class_ids: torch.Tensor) -> torch.Tensor:
    return class_part_scores(scores, class_ids).argmax(1)


@torch.no_grad()
def block_differences(model, points: torch.Tensor, class_ids: torch.Tensor, transform_idx: torch.Tensor) -> list[tuple[str, float]]:
    """Each EdgeConv and the head, fast against reference, fed the reference's own inputs and graphs."""
    out = []
    st = model.transform
    out.append(
        (
            "transform EdgeConv (mesh neighbours)",
            float((st.edge(points, transform_idx) - st.edge.forward_reference(points, transform_idx)).abs().max()),
        )
    )
    h = run_reference(st.lift, st.edge.forward_reference(points, transform_idx)).max(dim=-1)[0]
    x = torch.bmm(st.out(st.fc(h)).view(-1, 3, 3), points)
    feats = []
    for name, block in (("EdgeConv 1", model.edge1), ("EdgeConv 2", model.edge2), ("EdgeConv 3", model.edge3)):
        idx = reference_knn(x, model.k)
        ref = block.forward_reference(x, idx)
        out.append((f"{name} (feature-space k-NN)", float((block(x, idx) - ref).abs().max())))
        feats.append(ref)
        x = ref
    local = torch.cat(feats, dim=1)
    out.append(("1024-d lift", float((model.lift(local) - run_reference(model.lift, local)).abs().max())))
    return out


def stages_section(weights: Path, repeats: int) -> tuple[list[str], dict[int, dict[str, float]]]:
    """Every stage of one request without HTTP, at three upload sizes."""
    segmenter = Segmenter.from_file(weights)
    cls = resolve_class("mug")
    lines = [
        "| points uploaded | parse | resample | mesh neighbourhoods | network forward | carry-back | serialise JSON | total |",
        "|---|---|---|---|---|---|---|---|",
    ]
    medians: dict[int, dict[str, float]] = {}
    for n in SIZES:
        data = write_ply(bench_cloud(n), None)
        samples: dict[str, list[float]] = {s: [] for s in ("parse", "resample", "mesh", "model", "carry_back", "serialise", "total")}
        runs = repeats if n < 100_000 else max(5, repeats // 4)
        for i in range(runs + 2):
            t0 = time.perf_counter()
            result = segment_upload(segmenter, cls, data, "upload.ply", max_points=500_000)
            t1 = time.perf_counter()
            segment_response(result, cls, segmenter.card, 1000 * (t1 - t0)).model_dump_json()
            t2 = time.perf_counter()
            if i < 2:
                continue  # warm-up
            for s in ("parse", "resample", "mesh", "model", "carry_back"):
                samples[s].append(result.timings_ms[s])
            samples["serialise"].append(1000 * (t2 - t1))
            samples["total"].append(1000 * (t2 - t0))
        med = {s: float(np.median(v)) for s, v in samples.items()}
        p95 = {s: float(np.percentile(v, 95)) for s, v in samples.items()}
        medians[n] = med
        cells = " | ".join(f"{med[s]:.1f} ({p95[s]:.1f})" for s in samples)
        lines.append(f"| {n:,} | {cells} |")
    lines += [
        "",
        "Median ms (p95 in brackets). Mesh and forward always run on 2,048 resampled points; "
        "carry-back maps labels back to every uploaded point.",
    ]
    return lines, medians


def multipart_body(path: Path) -> tuple[Path, str]:
    boundary = "graspsegbenchboundary"
    cloud = io.BytesIO()
    np.save(cloud, bench_cloud(2048))
    body = (
        (
            f'--{boundary}\r\nContent-Disposition: form-data; name="class_id"\r\n\r\nmug\r\n'
            f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="mug.npy"\r\n'
            "Content-Type: application/octet-stream\r\n\r\n"
        ).encode()
        + cloud.getvalue()
        + f"\r\n--{boundary}--\r\n".encode()
    )
    path.write_bytes(body)
    return path, f"multipart/form-data; boundary={boundary}"


def hey_run(url: str, body: Path, content_type: str, concurrency: int, requests: int) -> dict:
    out = subprocess.run(
        [
            "hey",
            "-n",
            str(requests),
            "-c",
            str(concurrency),
            "-m",
            "POST",
            "-T",
            content_type,
            "-D",
            str(body),
            "-t",
            "120",
            "-o",
            "csv",
            url,
        ],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    rows = list(csv.DictReader(io.StringIO(out)))
    latency = np.array([1000 * float(r["response-time"]) for r in rows])
    ends = [float(r["offset"]) + float(r["response-time"]) for r in rows]
    wall = max(ends) - min(float(r["offset"]) for r in rows)
    errors = sum(1 for r in rows if r["status-code"] != "200")
    return {
        "requests": len(rows),
        "throughput": len(rows) / wall,
        "p50": float(np.percentile(latency, 50)),
        "p95": float(np.percentile(latency, 95)),
        "p99": float(np.percentile(latency, 99)),
        "errors": errors + (requests - len(rows)),  # non-200 answers and requests that never completed
    }


def same_request_ratio(url: str, body: Path, content_type: str, count: int = 40) -> dict:
    """One request at a time: each one's client-side latency beside the server's own mesh and
    forward time for that same request, so machine-speed swings between the stage table and the
    load run cannot move the ratio."""
    payload = body.read_bytes()
    latency, inner = [], []
    with httpx.Client(timeout=120) as client:
        for _ in range(count):
            started = time.perf_counter()
            response = client.post(url, content=payload, headers={"content-type": content_type})
            latency.append(1000 * (time.perf_counter() - started))
            response.raise_for_status()
            stages = response.json()["timings_ms"]
            inner.append(stages["mesh"] + stages["model"])
    p50, budget = float(np.median(latency)), float(np.median(inner))
    return {"requests": count, "p50": p50, "mesh_plus_forward": budget, "ratio": p50 / budget}


def interleaved_gain(url: str, body: Path, content_type: str, rounds: int = 3, requests: int = 40) -> list[float]:
    """Throughput at concurrency 4 over concurrency 1, measured in alternating rounds: the
    machine's speed swings between minutes, so a ratio of two runs far apart can mislead."""
    gains = []
    for _ in range(rounds):
        one = hey_run(url, body, content_type, 1, requests)["throughput"]
        four = hey_run(url, body, content_type, 4, requests)["throughput"]
        gains.append(four / one)
    return gains


def identical_answers(url: str, concurrency: int = 4, rounds: int = 4) -> dict:
    """Objects of several classes answered one at a time, then again all at once from
    ``concurrency`` client threads: the labels must not depend on what else was in flight."""
    from concurrent.futures import ThreadPoolExecutor

    uploads = []
    for name in IDENTICAL_CLASSES:
        buf = io.BytesIO()
        np.save(buf, bench_cloud(2048, seed=11, class_name=name))
        uploads.append((name, buf.getvalue()))

    def ask(item: tuple[str, bytes]) -> list[int]:
        name, payload = item
        with httpx.Client(timeout=120) as client:
            response = client.post(url, data={"class_id": name}, files={"file": ("cloud.npy", payload)})
            response.raise_for_status()
            return response.json()["labels"]

    alone = [ask(u) for u in uploads]
    with ThreadPoolExecutor(concurrency) as pool:
        together = list(pool.map(ask, uploads * rounds))
    same = sum(answer == alone[i % len(uploads)] for i, answer in enumerate(together))
    return {"answers": len(together), "identical": same}


def http_section(weights: Path) -> tuple[list[str], dict[str, dict[int, dict]], dict]:
    """hey results per server configuration and level, and the same-request ratio of the default."""
    if shutil.which("hey") is None:
        return ["Skipped: `hey` is not installed (`apt-get install hey`)."], {}, {}
    lines = [
        "| server configuration | concurrency | requests | throughput req/s | p50 ms | p95 ms | p99 ms | errors | server peak RSS MB |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    results: dict[str, dict[int, dict]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        body, content_type = multipart_body(Path(tmp) / "body")
        for name, settings in SERVER_CONFIGS.items():
            port = free_port()
            proc = start_server(weights, port, {**settings, "GRASPSEG_MAX_QUEUE": "64"})
            url = f"http://127.0.0.1:{port}/segment"
            try:
                hey_run(url, body, content_type, 2, 10)  # warm-up
                if name == DEFAULT_CONFIG:
                    same = same_request_ratio(url, body, content_type)
                    same["identical"] = identical_answers(url)
                    same["gains"] = interleaved_gain(url, body, content_type)
                results[name] = {}
                for concurrency, requests in LEVELS:
                    r = hey_run(url, body, content_type, concurrency, requests)
                    r["peak_rss_mb"] = rss_kb(proc.pid, "VmHWM") / 1024
                    results[name][concurrency] = r
                    lines.append(
                        f"| {name} | {concurrency} | {r['requests']} | {r['throughput']:.2f} | {r['p50']:.0f} | {r['p95']:.0f} "
                        f"| {r['p99']:.0f} | {r['errors']} | {r['peak_rss_mb']:.0f} |"
                    )
            finally:
                proc.terminate()
                proc.wait(60)
    lines += [
        "",
        f"Same requests, default configuration, one at a time ({same['requests']} requests, httpx, keep-alive): client p50 "
        f"{same['p50']:.0f} ms against a median {same['mesh_plus_forward']:.0f} ms of mesh + forward reported by the server "
        f"for those requests: **{same['ratio']:.2f}x**.",
        "",
        f"Concurrency 4 over concurrency 1, default configuration, in {len(same['gains'])} alternating rounds of 40 requests "
        f"each: {', '.join(f'{g:.2f}x' for g in same['gains'])} (median {float(np.median(same['gains'])):.2f}x).",
        "",
        f"Identical answers, default configuration: {same['identical']['identical']} of {same['identical']['answers']} "
        f"answers sent 4 at a time ({', '.join(IDENTICAL_CLASSES)}) equal the same objects' answers sent one at a time.",
    ]
    return lines, results, same


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--out", type=Path, default=ROOT / "reports" / "performance.md")
    parser.add_argument("--no-http", action="store_true", help="skip the HTTP load part")
    args = parser.parse_args(argv)
    torch.set_num_threads(2)
    started = time.perf_counter()
    fwd_lines, fwd = forward_section(args.weights, args.repeats)
    print("\n".join(fwd_lines), flush=True)
    tried_lines = alternatives_section(args.weights, args.repeats)
    print("\n".join(tried_lines), flush=True)
    stage_lines, stages = stages_section(args.weights, args.repeats)
    print("\n".join(stage_lines), flush=True)
    http_lines, http, same = ([], {}, {}) if args.no_http else http_section(args.weights)
    print("\n".join(http_lines), flush=True)
    s2048 = stages[2048]
    budget = s2048["mesh"] + s2048["model"]
    checks = [
        f"- Network forward: shipped TorchScript {fwd['speedup']:.2f}x the reference (target at least 3x). Max abs score "
        f"difference (target 1e-4): at most {fwd['diff64']:.1e} with both in float64 ({fwd['objects']} objects); in float32 "
        f"the served network is within 1e-4 of the exact answer on {fwd['served_exact']} of them, the float32 reference on "
        f"{fwd['reference_exact']}; served vs float32 reference on the mug {fwd['diff32']:.2e} (labels equal on "
        f"{100 * fwd['same_labels']:.2f}% of points)."
    ]
    checks.append(
        f"- Mesh stage at 2,048 points: p50 {s2048['mesh']:.1f} ms (target 15 ms or less). Forward: the shipped TorchScript's "
        f"median {fwd['forward_ms']:.1f} ms on 2 threads, {fwd['forward_one_thread_ms']:.1f} ms on 1 (target 40 ms or less); "
        f"the request's model stage (forward and smoothing) {s2048['model']:.1f} ms."
    )
    default = http.get(DEFAULT_CONFIG)
    if default:
        p50 = default[1]["p50"]
        checks.append(
            f"- `/segment` p50 at concurrency 1: {p50:.0f} ms = **{p50 / fwd['reference_ms']:.2f}x** the textbook reference "
            f"forward of the same run ({fwd['reference_ms']:.0f} ms; target 0.35x or less)."
        )
        gain = default[4]["throughput"] / default[1]["throughput"]
        checks.append(
            f"- Throughput, default configuration: {default[1]['throughput']:.2f} requests/s at concurrency 1, "
            f"{default[4]['throughput']:.2f} at 4 ({gain:.2f}x; in alternating rounds, median "
            f"**{float(np.median(same['gains'])):.2f}x**; target 1.5x or more), {default[16]['throughput']:.2f} at 16; "
            f"answers identical under load: {same['identical']['identical']}/{same['identical']['answers']}."
        )
        mesh, two, one = s2048["mesh"], fwd["forward_ms"], fwd["forward_one_thread_ms"]
        checks.append(
            f"- What a second request in flight can add: a lone request runs its mesh stage ({mesh:.0f} ms) on one core and "
            f"its forward on both ({two:.0f} ms); two in flight each run the mesh and a one-thread forward ({one:.0f} ms) "
            f"side by side, so the cores finish two requests per {mesh + one:.0f} ms against one per {mesh + two:.0f} ms: "
            f"at most **{(mesh + two) / ((mesh + one) / 2):.2f}x**, whatever the server does, because the lone forward "
            f"already gains {one / two:.2f}x from the second core."
        )
        checks.append(
            f"- End to end at concurrency 1: p50 {p50:.0f} ms = {p50 / budget:.2f}x the mesh + forward time of the same run "
            f"({s2048['mesh']:.0f} + {s2048['model']:.0f} = {budget:.0f} ms; target at most 1.25x)."
        )
        checks.append(
            f"- The same, request by request: client p50 {same['p50']:.0f} ms = {same['ratio']:.2f}x the server's own mesh + "
            f"forward time in those requests ({same['mesh_plus_forward']:.0f} ms; target at most 1.25x)."
        )
        errors16 = {name: r[16]["errors"] for name, r in http.items()}
        checks.append(f"- Errors at concurrency 16: {json.dumps(errors16)}.")
    text = [
        "# Performance",
        "",
        f"Produced by `python bench/performance.py` (`make bench`) in {time.perf_counter() - started:.0f} s on {machine()}, "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. Rerun it on a quiet machine to regenerate every number.",
        "",
        "## Network forward",
        "",
        *fwd_lines,
        "",
        "## Tried for the forward, not served",
        "",
        *tried_lines,
        "",
        "## Stages of one request (no HTTP)",
        "",
        *stage_lines,
        "",
        "## End to end over HTTP (uvicorn, loopback, `hey`)",
        "",
        "A 2,048-point mug as NPY per request.",
        "",
        *http_lines,
        "",
        "## Against the targets",
        "",
        *checks,
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(text) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
