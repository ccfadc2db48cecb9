"""Surface geometry for the 3D metrics, numpy only: even sampling, nearest neighbours,
point-to-triangle distances and the similarity transform (Umeyama) between point sets."""
import numpy as np


def face_areas(V, F):
    """V (N, 3), F (M, 3) -> (M,) triangle areas."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def face_normals(V, F, faces=None):
    """(M, 3) unit normals of the triangles F (or of F[faces]), right-handed in the winding; a
    degenerate triangle's is 0."""
    tri = V[F if faces is None else F[faces]]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def sample_surface(V, F, n, rng):
    """n points evenly (by area) on the mesh. Returns points (n, 3) and their faces (n,).

    rng: a numpy Generator, so that the same seed gives the same points."""
    V = np.asarray(V, np.float64)
    area = face_areas(V, F)
    total = area.sum()
    if not np.isfinite(total) or total <= 0:
        # a degenerate mesh has no surface to sample: fall back to its vertices
        idx = rng.integers(0, len(V), n) if len(V) else np.zeros(0, np.int64)
        fidx = np.zeros(len(idx), np.int64)
        return V[idx] if len(V) else np.zeros((0, 3)), fidx
    cdf = np.cumsum(area) / total
    f = np.minimum(np.searchsorted(cdf, rng.random(n), side="right"), len(F) - 1)
    r1 = np.sqrt(rng.random(n))
    r2 = rng.random(n)
    w0, w1, w2 = 1 - r1, r1 * (1 - r2), r1 * r2
    tri = V[F[f]]
    p = w0[:, None] * tri[:, 0] + w1[:, None] * tri[:, 1] + w2[:, None] * tri[:, 2]
    return p, f


def knn_brute(Q, R, k=1, block=1 << 22):
    """Brute-force k nearest neighbours of each row of Q (n, 3) among R (m, 3).

    Returns indices (n, k) and squared distances (n, k), nearest first. Blocks of rows keep the
    distance matrix at about `block` entries."""
    Q = np.asarray(Q, np.float64)
    R = np.asarray(R, np.float64)
    n, m = len(Q), len(R)
    k = min(k, m)
    idx = np.zeros((n, k), np.int64)
    d2 = np.zeros((n, k))
    if n == 0 or m == 0:
        return idx, d2
    rr = (R * R).sum(1)
    rows = max(1, block // m)
    for s in range(0, n, rows):
        q = Q[s:s + rows]
        d = (q * q).sum(1)[:, None] + rr[None, :] - 2.0 * q @ R.T
        np.maximum(d, 0, out=d)
        if k == 1:
            j = d.argmin(1)[:, None]
        else:
            j = np.argpartition(d, k - 1, axis=1)[:, :k]
            o = np.take_along_axis(d, j, 1).argsort(1)
            j = np.take_along_axis(j, o, 1)
        idx[s:s + rows] = j
        d2[s:s + rows] = ((Q[s:s + rows, None, :] - R[j]) ** 2).sum(2)
    return idx, d2


_OFFSETS = np.array([(i, j, l) for i in (-1, 0, 1) for j in (-1, 0, 1) for l in (-1, 0, 1)], np.int64)


def _grid_pass(Q, R, k, cell, lo, ext):
    """k nearest among the 27 grid cells around each query; ok where that is provably exact."""
    n = len(Q)
    dims = np.floor(ext / cell).astype(np.int64) + 3
    key_of = lambda c: (c[..., 0] * dims[1] + c[..., 1]) * dims[2] + c[..., 2]
    rkey = key_of(np.floor((R - lo) / cell).astype(np.int64) + 1)
    order = np.argsort(rkey, kind="stable")
    skey = rkey[order]
    qc = np.floor((Q - lo) / cell).astype(np.int64) + 1
    nkey = key_of(qc[:, None, :] + _OFFSETS[None])                     # (n, 27)
    start = np.searchsorted(skey, nkey, "left").ravel()
    counts = np.searchsorted(skey, nkey, "right").ravel() - start
    qrep = np.repeat(np.repeat(np.arange(n), 27), counts)
    local = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    cand = order[np.repeat(start, counts) + local]
    d2 = ((Q[qrep] - R[cand]) ** 2).sum(1)
    o = np.lexsort((d2, qrep))
    qrep, cand, d2 = qrep[o], cand[o], d2[o]
    per = np.bincount(qrep, minlength=n)
    first = np.cumsum(per) - per
    rank = np.arange(len(qrep)) - np.repeat(first, per)
    keep = rank < k
    idx = np.zeros((n, k), np.int64)
    dd = np.full((n, k), np.inf)
    idx[qrep[keep], rank[keep]] = cand[keep]
    dd[qrep[keep], rank[keep]] = d2[keep]
    # every point within one cell of a query is among its 27 cells: exact if the k-th is that near
    return idx, dd, dd[:, -1] <= cell * cell


def knn(Q, R, k=1, cell=None):
    """Exact k nearest neighbours of each row of Q (n, 3) among R (m, 3), through a uniform
    grid: a query looks at its own and the 26 surrounding cells, which hold every point within
    one cell size of it; queries whose k-th candidate is farther than that try again on a grid
    twice as coarse, and the last few are answered by brute force. Returns indices (n, k) and
    squared distances (n, k), nearest first.

    cell: the first grid's cell size; by default sized for points spread over a surface."""
    Q = np.asarray(Q, np.float64)
    R = np.asarray(R, np.float64)
    n, m = len(Q), len(R)
    k = min(k, m)
    if n * m <= 1 << 21 or k == 0:
        return knn_brute(Q, R, k)
    lo = np.minimum(Q.min(0), R.min(0))
    ext = np.maximum(np.maximum(Q.max(0), R.max(0)) - lo, 1e-12)
    if cell is None:
        area = (ext[0] * ext[1] + ext[1] * ext[2] + ext[2] * ext[0]) / 1.5   # a guess at the surface area
        cell = np.sqrt(k * area / (np.pi * m))
    cell = max(float(cell), float(ext.max()) / 2048)
    idx = np.zeros((n, k), np.int64)
    dd = np.zeros((n, k))
    pending = np.arange(n)
    for _ in range(4):   # queries far from every point (sets apart) go to brute force soon
        i, d, ok = _grid_pass(Q[pending], R, k, cell, lo, ext)
        idx[pending[ok]], dd[pending[ok]] = i[ok], d[ok]
        pending = pending[~ok]
        cell *= 2
        if len(pending) * 2 > n or len(pending) * 256 < n:
            break
    if len(pending):
        idx[pending], dd[pending] = knn_brute(Q[pending], R, k)
    return idx, dd


def vertex_faces(F, N, width=8):
    """(N, width) faces around each vertex, padded by repeating one of them (or face 0)."""
    F = np.asarray(F, np.int64)
    v = F.ravel()
    f = np.repeat(np.arange(len(F)), 3)
    o = np.argsort(v, kind="stable")
    v, f = v[o], f[o]
    cnt = np.bincount(v, minlength=N)
    first = np.cumsum(cnt) - cnt
    rank = np.arange(len(v)) - np.repeat(first, cnt)
    out = np.zeros((N, width), np.int64)
    keep = rank < width
    out[v[keep], rank[keep]] = f[keep]
    fill = np.where(cnt > 0, out[:, 0], 0)
    mask = np.arange(width)[None, :] >= np.minimum(cnt, width)[:, None]
    out[mask] = np.repeat(fill, width).reshape(N, width)[mask]
    return out


def face_pairs(F):
    """(E, 2) the pairs of faces that share an edge, each interior edge once: the edge (a, b) of
    one face met as (b, a) in another, as consistently wound triangles meet. Edges with one face,
    or wound the same way in both, are left out."""
    F = np.asarray(F, np.int64).reshape(-1, 3)
    if not len(F):
        return np.zeros((0, 2), np.int64)
    n = int(F.max()) + 1
    a = F.ravel()
    b = np.roll(F, -1, axis=1).ravel()
    face = np.repeat(np.arange(len(F)), 3)
    key, other = a * n + b, b * n + a
    order = np.argsort(key, kind="stable")
    pos = np.minimum(np.searchsorted(key[order], other), len(key) - 1)
    match = key[order][pos] == other
    mate = face[order][pos]
    keep = match & (face < mate)
    return np.stack([face[keep], mate[keep]], 1)


def folded_fraction(V, F, pairs=None, cos_limit=0.0):
    """The fraction of the interior edges (face_pairs) whose two faces' normals are more than
    arccos(cos_limit) apart (90 degrees at 0): the surface folds back on itself there, a crease a
    smooth body does not have. Degenerate faces count as folded. 0 for a mesh with no interior
    edge."""
    V = np.asarray(V, np.float64)
    F = np.asarray(F, np.int64).reshape(-1, 3)
    pairs = face_pairs(F) if pairs is None else pairs
    if not len(pairs):
        return 0.0
    n = face_normals(V, F)
    area = face_areas(V, F)
    cos = (n[pairs[:, 0]] * n[pairs[:, 1]]).sum(1)
    degenerate = (area[pairs[:, 0]] <= 0) | (area[pairs[:, 1]] <= 0)
    return float(np.mean((cos < cos_limit) | degenerate))


def closest_point_on_triangles(p, a, b, c):
    """Closest points of triangles (a, b, c) to points p, all (n, 3) (Ericson, Real-Time
    Collision Detection 5.1.5, vectorised). Degenerate triangles fall back to an edge/vertex."""
    ab, ac, ap = b - a, c - a, p - a
    bp, cp = p - b, p - c
    dot = lambda u, v: (u * v).sum(-1)
    d1, d2 = dot(ab, ap), dot(ac, ap)
    d3, d4 = dot(ab, bp), dot(ac, bp)
    d5, d6 = dot(ab, cp), dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    den = va + vb + vc
    safe = lambda x: np.where(np.abs(x) > 1e-300, x, 1.0)
    v = vb / safe(den)
    w = vc / safe(den)
    q = a + ab * v[:, None] + ac * w[:, None]
    # regions in reverse priority, so that Ericson's first matching test wins
    e = (d4 - d3) + (d5 - d6)
    m = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
    q = np.where(m[:, None], b + ((d4 - d3) / safe(e))[:, None] * (c - b), q)
    m = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    q = np.where(m[:, None], a + (d2 / safe(d2 - d6))[:, None] * ac, q)
    m = (d6 >= 0) & (d5 <= d6)
    q = np.where(m[:, None], c, q)
    m = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    q = np.where(m[:, None], a + (d1 / safe(d1 - d3))[:, None] * ab, q)
    m = (d3 >= 0) & (d4 <= d3)
    q = np.where(m[:, None], b, q)
    m = (d1 <= 0) & (d2 <= 0)
    q = np.where(m[:, None], a, q)
    return q


def point_to_surface(Q, V, F, samples, sample_faces, k=6, vf=None, kv=2):
    """Distance from each point Q (n, 3) to the surface of mesh (V, F).

    Candidate triangles of a point: those around its kv nearest mesh vertices (the right ones
    on a fine mesh) and those of its k nearest even surface samples (the right ones on a mesh of
    large triangles). Exact whenever the nearest triangle is among them, which is so for all
    but a few points, and never more than the distance to the nearest sample or vertex.
    vf: vertex_faces(F, len(V)), when the caller has it."""
    if len(Q) == 0:
        return np.zeros(0)
    vf = vertex_faces(F, len(V)) if vf is None else vf
    si, sd = knn(Q, samples, k)
    vi, vd = knn(Q, V, kv)
    cand = np.sort(np.concatenate([sample_faces[si], vf[vi].reshape(len(Q), -1)], 1), 1)
    n, kk = cand.shape
    # each (point, triangle) pair once: neighbouring vertices share most of their triangles
    uniq = np.ones(cand.shape, bool)
    uniq[:, 1:] = cand[:, 1:] != cand[:, :-1]
    rows, cols = np.nonzero(uniq)
    tri = V[F[cand[rows, cols]]]                      # (pairs, 3, 3)
    qq = Q[rows]
    cp = closest_point_on_triangles(qq, tri[:, 0], tri[:, 1], tri[:, 2])
    # rows are sorted and each has its first column: the minimum per row by reduceat
    d = np.minimum.reduceat(np.sqrt(((qq - cp) ** 2).sum(1)), np.searchsorted(rows, np.arange(n)))
    return np.minimum(d, np.sqrt(np.minimum(sd[:, 0], vd[:, 0])))


def umeyama(src, dst, with_scale=True):
    """Similarity (s, R, t) minimising sum |s R src + t - dst|^2 (Umeyama 1991).

    src, dst (n, 3). Returns s float, R (3, 3), t (3,)."""
    src = np.asarray(src, np.float64)
    dst = np.asarray(dst, np.float64)
    mu_s, mu_d = src.mean(0), dst.mean(0)
    xs, xd = src - mu_s, dst - mu_d
    var = (xs * xs).sum() / max(len(src), 1)
    cov = xd.T @ xs / max(len(src), 1)
    U, S, Vt = np.linalg.svd(cov)
    D = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[2, 2] = -1
    R = U @ D @ Vt
    s = float(np.trace(np.diag(S) @ D) / var) if (with_scale and var > 1e-300) else 1.0
    t = mu_d - s * R @ mu_s
    return s, R, t
