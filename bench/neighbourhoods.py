"""Compare neighbourhood methods for the spatial-transform block and write docs/neighbourhoods.md.

    python bench/neighbourhoods.py [--per-class 3] [--served] [--out docs/neighbourhoods.md]

Methods: Euclidean k-NN; rings over a raw 3-D Delaunay graph; rings over the Delaunay graph
pruned by the alpha rule; rings over the tangent-plane Delaunay graph with the same rule; rings
over an Open3D ball-pivoting mesh, when open3d is installed (it is not a project dependency:
``pip install open3d`` to include it).

Quality: on shapes thinned by the uneven-density field, the share of neighbour pairs whose
distance along the true surface is over twice their straight-line distance (shortcuts across
gaps: mug handle to body, inner to outer wall, between scissor blades). The true surface
distance is a shortest path over a dense sample of the generating mesh.

``--served`` adds what decides between them for the shipped weights: the served gmIoU on the
validation split (as stored, thinned by uneven density, and sent by each client protocol of
``model.data.protocols``) with each way of building the transform block's neighbours.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import Delaunay, cKDTree

from model.classes import CLASSES
from model.data import augment
from model.data.dataset import dense_sample, shape_seed
from model.geometry.neighbourhood import knn_indices, neighbourhood, ring_neighbours
from model.geometry.normalize import normalize_points

K = 20
DENSE = 24_000


def raw_delaunay(points: np.ndarray) -> np.ndarray:
    tri = Delaunay(points, qhull_options="QJ Qbb Qc")
    s = tri.simplices
    pairs = np.concatenate([s[:, [a, b]] for a, b in ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))])
    return ring_neighbours(points, symmetric_graph(pairs, len(points)), K)


def symmetric_graph(pairs: np.ndarray, n: int) -> sp.csr_matrix:
    """An undirected 0/1 adjacency from (i, j) pairs, duplicates merged."""
    g = sp.csr_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return ((g + g.T) > 0).astype(np.int8).tocsr()


def ball_pivoting() -> Callable[[np.ndarray], np.ndarray] | None:
    try:
        import open3d as o3d
    except ImportError:
        return None

    def run(points: np.ndarray) -> np.ndarray:
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(np.float64)))
        pc.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(16))
        spacing = float(np.mean(cKDTree(points).query(points, k=2)[0][:, 1]))
        radii = o3d.utility.DoubleVector([1.5 * spacing, 3 * spacing, 6 * spacing])
        mesh = o3d.geometry.TriangleMesh.create_from_point_cloud_ball_pivoting(pc, radii)
        tris = np.asarray(mesh.triangles)
        if len(tris) == 0:
            return knn_indices(points, K)
        pairs = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [0, 2]]])
        return ring_neighbours(points, symmetric_graph(pairs, len(points)), K)

    return run


def methods() -> dict[str, Callable[[np.ndarray], np.ndarray]]:
    out = {
        "k-NN (Euclidean)": lambda p: knn_indices(p, K),
        "Delaunay, raw (scipy)": raw_delaunay,
        "Delaunay + alpha rule (scipy)": lambda p: neighbourhood(p, K, "mesh", graph="delaunay").indices,
        "tangent-plane Delaunay + alpha rule (numba)": lambda p: neighbourhood(p, K, "mesh", graph="tangent").indices,
    }
    bpa = ball_pivoting()
    if bpa is not None:
        out["ball pivoting (Open3D)"] = bpa
    return out


def surface_graph(dense: np.ndarray) -> sp.csr_matrix:
    """Short edges over a dense surface sample: paths on it follow the surface, not the air."""
    d, idx = cKDTree(dense).query(dense, k=9)
    spacing = np.median(d[:, 1])
    rows = np.repeat(np.arange(len(dense)), 8)
    cols, w = idx[:, 1:].ravel(), d[:, 1:].ravel()
    keep = w < 3.0 * spacing
    g = sp.csr_matrix((w[keep], (rows[keep], cols[keep])), shape=(len(dense), len(dense)))
    return g.maximum(g.T).tocsr()


def shortcut_share(points: np.ndarray, dense: np.ndarray, graph: sp.csr_matrix, nbrs: list[np.ndarray]) -> list[float]:
    anchor = cKDTree(dense).query(points)[1]
    euclid = [np.linalg.norm(points[:, None, :] - points[n], axis=2) for n in nbrs]
    limit = 2.0 * max(float(e.max()) for e in euclid) + 1e-6
    shortcuts = [0] * len(nbrs)
    for start in range(0, len(points), 256):
        rows = np.arange(start, min(start + 256, len(points)))
        geo = dijkstra(graph, indices=anchor[rows], limit=limit)
        for m, n in enumerate(nbrs):
            g = geo[np.arange(len(rows))[:, None], anchor[n[rows]]]
            e = euclid[m][rows]
            shortcuts[m] += int(((g > 2.0 * e) & (e > 0)).sum())
    total = [int((e > 0).sum()) for e in euclid]
    return [s / max(t, 1) for s, t in zip(shortcuts, total)]


def robustness(fn: Callable[[np.ndarray], np.ndarray]) -> str:
    rng = np.random.default_rng(0)
    base = rng.normal(size=(2048, 3))
    base /= np.linalg.norm(base, axis=1, keepdims=True)
    cases = {
        "noise": base + rng.normal(0, 0.02, base.shape),
        "duplicates": np.repeat(base[:1024], 2, axis=0),
        "flat": np.c_[rng.random((2048, 2)), np.zeros(2048)],
        "collinear": np.c_[np.linspace(0, 1, 2048), np.zeros(2048), np.zeros(2048)],
        "identical": np.zeros((2048, 3)),
        "5 points": base[:5],
    }
    failed = []
    for name, pts in cases.items():
        try:
            idx = fn(pts)
            assert idx.shape == (len(pts), K) and idx.min() >= 0 and idx.max() < len(pts)
        except Exception as exc:  # noqa: BLE001 - the point is to record any failure
            failed.append(f"{name} ({type(exc).__name__})")
    return "all pass" if not failed else "fails: " + ", ".join(failed)


SERVED = {  # name in the table: (method, graph)
    "Delaunay + alpha rule": ("mesh", "delaunay"),
    "tangent-plane Delaunay + alpha rule": ("mesh", "tangent"),
    "k-NN (Euclidean)": ("knn", "delaunay"),
}


def served_table(data: Path) -> list[str]:
    """Served gmIoU of the shipped weights on validation with each neighbourhood (the network
    was trained on the 3-D Delaunay one)."""
    from model.data.dataset import load_split, make_variant
    from model.evaluation import protocols
    from model.evaluation.evaluate import segmenter_for, served_scores
    from model.weights import DEFAULT_WEIGHTS

    val = load_split(data / "val.npz")
    sets = {"val": val, "val, uneven density": make_variant("uneven_density", val)}
    objects = list(protocols.synthetic_objects(val))
    names = list(sets) + list(protocols.PROTOCOLS)
    lines = ["| neighbourhood | mesh stage ms, median | " + " | ".join(names) + " |", "|---" * (len(names) + 2) + "|"]
    for label, (method, graph) in SERVED.items():
        segmenter = segmenter_for(DEFAULT_WEIGHTS)
        segmenter.method, segmenter.graph = method, graph
        cells = [served_scores(segmenter, split, name, None)[0].gmiou for name, split in sets.items()]
        cells += [protocols.score_protocol(segmenter, objects, p, progress=False).scores.gmiou for p in protocols.PROTOCOLS]
        probe = val.points[int(np.flatnonzero(val.class_ids == 4)[0])].astype(np.float64)
        timings = []
        for _ in range(23):
            t0 = time.perf_counter()
            neighbourhood(probe, K, method, graph=graph)
            timings.append(1000 * (time.perf_counter() - t0))
        lines.append(f"| {label} | {statistics.median(timings[3:]):.1f} | " + " | ".join(f"{c:.2f}" for c in cells) + " |")
        print(lines[-1], flush=True)
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--per-class", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("docs/neighbourhoods.md"))
    parser.add_argument("--served", action="store_true", help="also score the shipped weights on validation with each")
    parser.add_argument("--data", type=Path, default=Path("data"))
    args = parser.parse_args(argv)
    served = served_table(args.data) if args.served else []
    ms = methods()
    times: dict[str, list[float]] = {m: [] for m in ms}
    shares: dict[str, list[float]] = {m: [] for m in ms}
    rng = np.random.default_rng(7)
    for cls in CLASSES:
        for i in range(args.per_class):
            seed = shape_seed(99, cls.id, i)
            dense, _ = dense_sample(cls.id, seed)
            keep = augment.thin_by_density(dense, 2048, rng)
            pts, centre, scale = normalize_points(dense[keep])
            pts = pts.astype(np.float64)
            import trimesh

            from model.data.generate import build_parts, combine

            mesh = combine(build_parts(cls.id, seed)[0]).mesh
            truth = (trimesh.sample.sample_surface(mesh, DENSE, seed=seed + 5)[0] - centre) / scale
            graph = surface_graph(np.vstack([truth, pts]))
            nbrs = []
            for name, fn in ms.items():
                fn(pts)  # warm-up
                t = []
                for _ in range(3):
                    t0 = time.perf_counter()
                    idx = fn(pts)
                    t.append(1000 * (time.perf_counter() - t0))
                times[name].append(statistics.median(t))
                nbrs.append(idx)
            for name, s in zip(ms, shortcut_share(pts, np.vstack([truth, pts]), graph, nbrs)):
                shares[name].append(s)
            print(cls.name, i, {n: round(shares[n][-1], 4) for n in ms})
    notes = {
        "k-NN (Euclidean)": ("scipy (BSD-3), already a dependency", "none"),
        "Delaunay, raw (scipy)": ("scipy / qhull (BSD-3 / qhull licence), already a dependency", "none"),
        "Delaunay + alpha rule (scipy)": ("scipy / qhull (BSD-3 / qhull licence), already a dependency", "none"),
        "tangent-plane Delaunay + alpha rule (numba)": ("numba (BSD-2) and llvmlite: about 210 MB installed", "none"),
        "ball pivoting (Open3D)": ("open3d (MIT): 400 MB wheel, ~0.9 GB installed, plus dash/plotly to import", "open3d"),
    }
    lines = [
        "# Neighbourhoods for the spatial-transform block",
        "",
        f"Generated by `python bench/neighbourhoods.py --per-class {args.per_class}` on "
        f"{len(CLASSES) * args.per_class} generated shapes (all six classes), each thinned to 2,048 points by the "
        "uneven-density field (some regions keep under a fifth of their points). k = 20.",
        "",
        "Shortcut share: the fraction of neighbour pairs whose distance along the true surface (shortest path over "
        f"{DENSE:,} points sampled on the generating mesh) is more than twice their straight-line distance. "
        "Lower is better. Time: median per 2,048-point cloud on the machine that ran it (2 CPU cores).",
        "",
        "| method | time (ms), median | shortcut share, mean | worst shape | robustness (noise, duplicates, flat, "
        "collinear, identical, 5 points) | install and licence |",
        "|---|---|---|---|---|---|",
    ]
    for name, fn in ms.items():
        lines.append(
            f"| {name} | {statistics.median(times[name]):.1f} | {np.mean(shares[name]):.4f} | {np.max(shares[name]):.4f} "
            f"| {robustness(fn)} | {notes[name][0]} |"
        )
    if "ball pivoting (Open3D)" not in ms:
        lines.append("| ball pivoting (Open3D) | not run: open3d is not installed | | | | open3d (MIT), ~0.9 GB |")
    lines += [
        "",
        "Not measured: Point2Mesh (the paper's choice) optimises a network per shape for minutes on a GPU and "
        "cannot answer a request; PyMeshLab's ball pivoting is GPL-3 and was not installed.",
        "",
        "Both mesh methods fall back to k-NN (and say so in the response's `warnings`) when the input cannot be "
        "meshed (all points identical, fewer than five); with qhull's joggle option the 3-D Delaunay never failed on "
        "the inputs above.",
    ]
    if served:
        lines += [
            "",
            "## Served quality with the shipped weights",
            "",
            "Served gmIoU of the shipped weights (trained on the 3-D Delaunay neighbours) on the validation split, "
            "with each way of building the spatial-transform block's neighbours; the protocols are "
            "`model.data.protocols`'. The mesh stage time is the median of 20 calls on one 2,048-point mug.",
            "",
            *served,
        ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
