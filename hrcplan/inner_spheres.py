"""Spheres inside a closed triangle mesh, each verified: a cheap proof that the mesh collides.

A closed mesh (every edge shared by an even number of triangles) splits space into regions; a
point whose rays cross the surface an odd number of times lies in a bounded one, which lies inside
the mesh's convex hull. A sphere around such a point, no larger than the point's distance to the
surface, lies in that region. If a convex solid meets the sphere and not the surface, it lies
entirely in the region and so inside the hull: a solid too large to fit in the hull (see
:func:`hull_bounds`) that meets the sphere therefore crosses the surface, i.e. collides with the mesh.

:func:`inscribed_spheres` places up to ``count`` spheres along the mesh's interior, largest first,
and verifies each exactly (point-in-mesh by ray parity along three directions, distance to every
triangle). :func:`mesh_key` names a mesh by its content, for :mod:`hrcplan.geometry_cache`.
"""

from __future__ import annotations

import hashlib

import numpy as np

SPHERES_PER_MESH = 8
CANDIDATES = 1500  # grid points tried as centres per mesh
SHRINK_M = 1e-7  # each verified radius is this much smaller than the distance to the surface
# three generic ray directions (no triangle edge of a CAD mesh is parallel to them)
_RAYS = np.array([[0.5773, 0.5774, 0.5775], [-0.2672, 0.8017, 0.5346], [0.7071, -0.1414, 0.6928]])


def mesh_arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) m and triangles (m, 3) int of a Coal BVH model."""
    vertices = np.asarray(mesh.vertices(), dtype=float)
    triangles = np.array([[t[0], t[1], t[2]] for t in (mesh.tri_indices(i) for i in range(mesh.num_tris))],
                         dtype=np.int64).reshape(-1, 3)
    return vertices, triangles


def mesh_key(vertices: np.ndarray, triangles: np.ndarray) -> str:
    """A hex digest of a mesh's vertices and triangles."""
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(vertices, dtype=np.float64).tobytes())
    digest.update(np.ascontiguousarray(triangles, dtype=np.int64).tobytes())
    return digest.hexdigest()


def is_closed(vertices: np.ndarray, triangles: np.ndarray) -> bool:
    """Whether every edge (vertices merged by position) belongs to an even number of triangles."""
    if not len(triangles):
        return False
    _, merged = np.unique(vertices, axis=0, return_inverse=True)
    tri = merged.ravel()[triangles]
    if np.any((tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2]) | (tri[:, 0] == tri[:, 2])):
        return False
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return bool(np.all(counts % 2 == 0))


def triangle_distances(points: np.ndarray, vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """The distance (m) of each point (P, 3) to the nearest triangle of the mesh: (P,).

    Closest point on a triangle by its Voronoi regions (Ericson, Real-Time Collision Detection 5.1.5)."""
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    out = np.empty(len(points))
    for start in range(0, len(points), 256):
        p = points[start:start + 256, None, :]
        ab, ac, ap = b - a, c - a, p - a
        d1, d2 = (ab * ap).sum(-1), (ac * ap).sum(-1)
        bp = p - b
        d3, d4 = (ab * bp).sum(-1), (ac * bp).sum(-1)
        cp = p - c
        d5, d6 = (ab * cp).sum(-1), (ac * cp).sum(-1)
        va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
        with np.errstate(divide="ignore", invalid="ignore"):
            denom = 1.0 / (va + vb + vc)
            v, w = vb * denom, vc * denom  # inside the face
            closest = a + ab * v[..., None] + ac * w[..., None]
            regions = [
                ((d1 <= 0) & (d2 <= 0), a + 0 * p),
                ((d3 >= 0) & (d4 <= d3), b + 0 * p),
                ((d6 >= 0) & (d5 <= d6), c + 0 * p),
                ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + ab * (d1 / (d1 - d3))[..., None]),
                ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + ac * (d2 / (d2 - d6))[..., None]),
                ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),
                 b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))[..., None]),
            ]
        for mask, point in reversed(regions):  # the first region that applies wins
            closest = np.where(mask[..., None], point, closest)
        out[start:start + 256] = np.sqrt(((p - closest) ** 2).sum(-1)).min(axis=1)
    return out


def ray_crossings(points: np.ndarray, vertices: np.ndarray, triangles: np.ndarray, direction: np.ndarray
                  ) -> np.ndarray:
    """How many triangles the ray from each point (P, 3) along ``direction`` crosses: (P,) int
    (Moller-Trumbore; a ray through an edge or vertex counts for every triangle it touches)."""
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    e1, e2 = b - a, c - a
    h = np.cross(direction, e2)
    det = (e1 * h).sum(-1)
    usable = np.abs(det) > 1e-14
    inv = np.where(usable, 1.0 / np.where(usable, det, 1.0), 0.0)
    out = np.empty(len(points), dtype=np.int64)
    for start in range(0, len(points), 256):
        s = points[start:start + 256, None, :] - a
        u = (s * h).sum(-1) * inv
        qv = np.cross(s, e1)
        v = (qv @ direction) * inv
        t = (qv * e2).sum(-1) * inv
        hit = usable & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        out[start:start + 256] = hit.sum(axis=1)
    return out


def inside(points: np.ndarray, vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Whether each point (P, 3) is inside the closed mesh: an odd number of crossings along each of
    three ray directions (points where the directions disagree count as outside): (P,) bool."""
    odd = [ray_crossings(points, vertices, triangles, d / np.linalg.norm(d)) % 2 == 1 for d in _RAYS]
    return odd[0] & odd[1] & odd[2]


def inscribed_spheres(vertices: np.ndarray, triangles: np.ndarray, count: int = SPHERES_PER_MESH
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``count`` spheres inside a closed mesh: centres (K, 3) and radii (K,) m, mesh frame.

    Candidates are the points of a grid of about :data:`CANDIDATES` points over the mesh's bounding
    box that lie inside the mesh, each with the largest sphere it can hold: its exact distance to the
    surface less :data:`SHRINK_M`. The spheres are chosen greedily, each covering the most interior
    grid points the chosen ones leave uncovered (most of the volume). An open mesh gets none."""
    if not is_closed(vertices, triangles):
        return np.zeros((0, 3)), np.zeros(0)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    extent = np.maximum(hi - lo, 1e-9)
    step = float(np.prod(extent) / CANDIDATES) ** (1 / 3)
    axes = [lo[i] + step / 2 + np.arange(max(1, int(extent[i] / step))) * step for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    grid = grid[inside(grid, vertices, triangles)]
    if not len(grid):
        return np.zeros((0, 3)), np.zeros(0)
    radius = triangle_distances(grid, vertices, triangles) - SHRINK_M
    keep = radius > 0
    grid, radius = grid[keep], radius[keep]
    # greedy cover of the interior grid: each next sphere covers the most grid points not yet covered
    covers = np.sqrt(((grid[:, None] - grid[None]) ** 2).sum(-1)) < radius[:, None]  # [sphere, point]
    uncovered = np.ones(len(grid), dtype=bool)
    chosen: list[int] = []
    while len(chosen) < count and uncovered.any():
        gain = covers[:, uncovered].sum(axis=1)
        best = int(np.argmax(gain))
        if gain[best] == 0:
            break
        chosen.append(best)
        uncovered &= ~covers[best]
    return grid[chosen].reshape(-1, 3), radius[chosen]


def hull_bounds(vertices: np.ndarray) -> tuple[float, float]:
    """(diameter, inradius bound) m of the convex hull of ``vertices`` (n, 3): the largest distance
    between two vertices, and half the hull's smallest width over 55 directions, which is at least
    the radius of any ball inside the hull. A solid with a larger diameter or a larger inscribed
    ball does not fit in the hull."""
    v = np.asarray(vertices, dtype=float)
    diameter = max(float(np.sqrt(((v[i:i + 512, None] - v[None]) ** 2).sum(-1)).max())
                   for i in range(0, len(v), 512))
    centred = v - v.mean(axis=0)
    _, _, principal = np.linalg.svd(centred, full_matrices=False)
    grid = np.stack(np.meshgrid(*[np.array([-1.0, 0.0, 1.0])] * 3, indexing="ij"), -1).reshape(-1, 3)
    grid = grid[np.abs(grid).sum(1) > 0]
    directions = np.concatenate([principal, grid, grid @ principal])
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    widths = np.ptp(centred @ directions.T, axis=0)
    return diameter, float(widths.min() / 2)
