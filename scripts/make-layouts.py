#!/usr/bin/env python3
"""Compute mien's layout files from the ICT-FaceKit neutral mesh.

Writes (paths relative to the repo root):
  layouts/portrait.csv          71 portrait control points (vertex ids, regions, curves, mirrors)
  layouts/markers.csv           90 virtual mocap markers (vertex ids, regions, stable flag, mirrors)
  docs/images/layout-neutral.png  frontal projection of the neutral face with both layouts

Pure Python (no numpy). Deterministic: running it again rewrites identical files.

  python3 scripts/make-layouts.py [--data DIR] [--check-png OUT.png]

--check-png also renders the portrait on a jawOpen + mouthSmile_L + mouthSmile_R face
(0.6 / 0.7 / 0.7), for eyeballing; that image is not part of the repo.

How the points are found (all on the generic neutral mesh, face region = vertices 0..9408,
polygons 0..9229):
  * eyes: the face region has a boundary loop (hole) at each eye opening. That loop sits
    behind the lid; rings of vertices around it are found by graph distance. Ring 2 is the
    front edge of the lid margin (the ring whose frontal projection encloses the smallest
    area, and the one ICT's dlib eye landmarks sit on): that is the eye outline. Corners =
    its extreme-x vertices; 4 upper and 4 lower points at equal 2D arc length between them.
  * lips, inner line: the mouth hole is surrounded by rings too; the upper lip's contact line
    is the ring through dlib landmark 62, the lower lip's the ring through landmark 66 (the
    rings of least projected area). Corners = dlib 60/64; 5 points per lip at equal arc length.
  * lips, outer (vermilion) contour, nose, upper brow edge: geodesic (Dijkstra) paths on the
    mesh through ICT's dlib-68 landmark vertices, resampled where needed.
  * brow lower edge: the mesh has no brow geometry, so the lower edge is the upper edge
    (dlib 17-26, which mark the brow's upper boundary) offset downward, perpendicular to the
    brow, by a thickness tapering from 0.9 cm at the head to 0 at the tail.
  * markers: 2D target positions of a typical facial mocap set on the subject's left half and
    the midline, snapped to the frontmost face-region vertex; the right half is mirrored.
    The mesh is exactly left/right symmetric, so mirrors are vertex-exact.
"""
import argparse
import gzip
import json
import math
import os
import subprocess
import sys
from collections import defaultdict

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NFACE_VERTS = 9409  # face region = vertices 0..9408
NFACE_POLYS = 9230  # its polygons = faces 0..9229

EXPRESSIONS = None  # filled from vertex_indices.json


# ----------------------------------------------------------------------------- loading
def load_obj(path, faces=False, nverts=None):
    verts, polys = [], []
    with gzip.open(path, "rt") as f:
        for line in f:
            if line.startswith("v "):
                p = line.split()
                verts.append((float(p[1]), float(p[2]), float(p[3])))
                if nverts and len(verts) >= nverts and not faces:
                    break
            elif faces and line.startswith("f "):
                polys.append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
    return (verts, polys) if faces else verts


def dist2(a, b):
    return math.hypot(a[0] - b[0], a[1] - b[1])


def dist3(a, b):
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))


class Mesh:
    def __init__(self, V, F):
        self.V = V
        self.F = F[:NFACE_POLYS]
        self.nb = defaultdict(set)
        ecount = defaultdict(int)
        for f in self.F:
            for i in range(len(f)):
                a, b = f[i], f[(i + 1) % len(f)]
                self.nb[a].add(b)
                self.nb[b].add(a)
                ecount[(min(a, b), max(a, b))] += 1
        self.bedges = sorted(e for e, c in ecount.items() if c == 1)
        # vertex normals (Newell polygon normals, summed)
        N = [[0.0, 0.0, 0.0] for _ in range(NFACE_VERTS)]
        for f in self.F:
            n = [0.0, 0.0, 0.0]
            for i in range(len(f)):
                p, q = V[f[i]], V[f[(i + 1) % len(f)]]
                n[0] += (p[1] - q[1]) * (p[2] + q[2])
                n[1] += (p[2] - q[2]) * (p[0] + q[0])
                n[2] += (p[0] - q[0]) * (p[1] + q[1])
            for v in f:
                for k in range(3):
                    N[v][k] += n[k]
        self.N = []
        for n in N:
            l = math.sqrt(sum(c * c for c in n)) or 1.0
            self.N.append(tuple(c / l for c in n))
        self.loops = self._loops()

    def _loops(self):
        adj = defaultdict(list)
        for a, b in self.bedges:
            adj[a].append(b)
            adj[b].append(a)
        seen, loops = set(), []
        for s in sorted(adj):
            if s in seen:
                continue
            loop, prev, cur = [s], None, s
            seen.add(s)
            while True:
                nx = sorted(n for n in adj[cur] if n != prev and n not in seen)
                if not nx:
                    break
                prev, cur = cur, nx[0]
                seen.add(cur)
                loop.append(cur)
            loops.append(loop)
        return loops

    def ring_dist(self, sources, kmax):
        d = {v: 0 for v in sources}
        front = sorted(sources)
        for k in range(1, kmax + 1):
            nf = []
            for v in front:
                for n in sorted(self.nb[v]):
                    if n not in d:
                        d[n] = k
                        nf.append(n)
            front = nf
        return d

    def dijkstra_path(self, a, b, allowed=None):
        import heapq
        V = self.V
        dist, prev = {a: 0.0}, {}
        h = [(0.0, a)]
        while h:
            d, v = heapq.heappop(h)
            if v == b:
                break
            if d > dist[v]:
                continue
            for n in sorted(self.nb[v]):
                if allowed is not None and n not in allowed and n != b:
                    continue
                nd = d + dist3(V[v], V[n])
                if nd < dist.get(n, 1e18) - 1e-12:
                    dist[n] = nd
                    prev[n] = v
                    heapq.heappush(h, (nd, n))
        path = [b]
        while path[-1] != a:
            path.append(prev[path[-1]])
        return path[::-1]

    def path_through(self, anchors, allowed=None):
        out = [anchors[0]]
        for a, b in zip(anchors, anchors[1:]):
            out += self.dijkstra_path(a, b, allowed)[1:]
        return out


def resample(mesh, path, fracs):
    """Vertices of `path` nearest (in 2D arc length) to the given arc-length fractions."""
    V = mesh.V
    cum = [0.0]
    for a, b in zip(path, path[1:]):
        cum.append(cum[-1] + dist2(V[a], V[b]))
    total = cum[-1]
    out = []
    for t in fracs:
        s = t * total
        j = min(range(len(path)), key=lambda i: (abs(cum[i] - s), i))
        out.append(path[j])
    return out


def point_on_path(mesh, path, t):
    """2D point and unit tangent at arc-length fraction t of a vertex path."""
    V = mesh.V
    cum = [0.0]
    for a, b in zip(path, path[1:]):
        cum.append(cum[-1] + dist2(V[a], V[b]))
    s = t * cum[-1]
    for i in range(len(path) - 1):
        if cum[i + 1] >= s or i == len(path) - 2:
            a, b = V[path[i]], V[path[i + 1]]
            seg = cum[i + 1] - cum[i] or 1.0
            u = (s - cum[i]) / seg
            p = (a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]))
            l = dist2(a, b) or 1.0
            return p, ((b[0] - a[0]) / l, (b[1] - a[1]) / l)


class Snapper:
    """Snap a 2D target to the frontmost (visible) face-region vertex near it."""

    def __init__(self, mesh, exclude=()):
        self.mesh = mesh
        self.cands = [i for i in range(NFACE_VERTS) if mesh.N[i][2] > 0.25 and i not in exclude]

    def snap(self, p, r=0.3):
        V = self.mesh.V
        cands = self.cands
        if p[0] == 0.0:  # midline target: stay on the midline
            cands = [i for i in cands if V[i][0] == 0.0]
        near = [i for i in cands if dist2(V[i], p) < r]
        if near:
            zmax = max(V[i][2] for i in near)
            front = [i for i in near if V[i][2] > zmax - 0.5]
            return min(front, key=lambda i: (dist2(V[i], p), i))
        return min(cands, key=lambda i: (dist2(V[i], p), i))


def mirror_vertex(mesh, v, pool=None):
    V = mesh.V
    x, y, z = V[v]
    pool = range(NFACE_VERTS) if pool is None else pool
    return min(pool, key=lambda i: (dist3(V[i], (-x, y, z)), i))


# ----------------------------------------------------------------------------- portrait
def eye_points(mesh, loop, side):
    """Ring-2 lid margin -> [inner corner, upper x4 (inner->outer), outer corner, lower x4 (outer->inner)]."""
    V = mesh.V
    d = mesh.ring_dist(loop, 2)
    ring = [v for v, k in d.items() if k == 2]
    cx = sum(V[v][0] for v in ring) / len(ring)
    cy = sum(V[v][1] for v in ring) / len(ring)
    ring.sort(key=lambda v: math.atan2(V[v][1] - cy, V[v][0] - cx))
    sgn = 1 if side == "left" else -1
    inner = min(ring, key=lambda v: (sgn * V[v][0], v))
    outer = max(ring, key=lambda v: (sgn * V[v][0], v))
    i, o = ring.index(inner), ring.index(outer)
    n = len(ring)
    arc1 = [ring[(i + k) % n] for k in range((o - i) % n + 1)]
    arc2 = [ring[(o + k) % n] for k in range((i - o) % n + 1)]
    if sum(V[v][1] for v in arc1) / len(arc1) > sum(V[v][1] for v in arc2) / len(arc2):
        upper, lower = arc1, arc2[::-1]
    else:
        upper, lower = arc2[::-1], arc1
    # upper: inner->outer ; lower: inner->outer
    if upper[0] != inner:
        upper = upper[::-1]
    if lower[0] != inner:
        lower = lower[::-1]
    fr = [k / 5 for k in range(1, 5)]
    up = resample(mesh, upper, fr)
    lo = resample(mesh, lower, fr)
    pts = [(inner, "inner_corner", "")] + [(v, "upper_%d" % (k + 1), "") for k, v in enumerate(up)]
    pts += [(outer, "outer_corner", "")] + [(v, "lower_%d" % (4 - k), "") for k, v in enumerate(lo[::-1])]
    return pts


def brow_points(mesh, lm, side, snapper):
    """Closed outline: lower edge inner->tail (4, the last is the tail), upper edge outer->inner (4)."""
    ids = [lm[k] for k in (range(22, 27) if side == "left" else range(21, 16, -1))]  # inner -> outer
    path = mesh.path_through(ids)  # upper edge, inner -> outer
    V = mesh.V
    pts = []
    for k, t in enumerate((0.0, 1 / 3, 2 / 3)):
        (px, py), _ = point_on_path(mesh, path, t)
        h = 0.9 * math.sqrt(1.0 - t)  # thickness tapering head -> tail, measured straight down
        pts.append((snapper.snap((px, py - h), 0.25), "lower_%d" % k, ""))
    pts.append((path[-1], "tail", "dlib %d" % (26 if side == "left" else 17)))
    up = resample(mesh, path, (0.75, 0.5, 0.25))
    pts += [(v, "upper_%d" % (2 - k + 1), "") for k, v in enumerate(up)]  # upper_3 (outer) .. upper_1
    pts.append((path[0], "upper_0", "dlib %d" % (22 if side == "left" else 21)))
    return pts


def build_portrait(mesh, lm):
    V = mesh.V
    loops = mesh.loops
    def centroid(L):
        return (sum(V[v][0] for v in L) / len(L), sum(V[v][1] for v in L) / len(L))
    big = max(loops, key=len)
    holes = [L for L in loops if L is not big]
    eyeL = max(holes, key=lambda L: centroid(L)[0])
    eyeR = min(holes, key=lambda L: centroid(L)[0])
    mouth = min(holes, key=lambda L: centroid(L)[1])
    assert centroid(eyeL)[0] > 1 and centroid(eyeR)[0] < -1 and centroid(mouth)[1] < -1

    snapper = Snapper(mesh)
    rows = []  # (name, vertex, region, curve, closed, note)

    def add(curve, region, closed, pts, regfun=None):
        for v, nm, note in pts:
            reg = regfun(nm) if regfun else region
            rows.append(("%s_%s" % (curve, nm), v, reg, curve, closed, note))

    # brows and eyes (subject's right first = image left, then subject's left)
    add("brow_right", "right_brow", 1, brow_points(mesh, lm, "right", snapper))
    add("brow_left", "left_brow", 1, brow_points(mesh, lm, "left", snapper))
    add("eye_right", "right_eye", 1, eye_points(mesh, eyeR, "right"))
    add("eye_left", "left_eye", 1, eye_points(mesh, eyeL, "left"))

    # nose: bridge (dlib 27-30, top -> tip), base (dlib 31-35, image left -> right)
    add("nose_bridge", "nose", 0, [(lm[k], "%d" % i, "dlib %d" % k) for i, k in enumerate(range(27, 31))])
    add("nose_base", "nose", 0, [(lm[k], "%d" % i, "dlib %d" % k) for i, k in enumerate(range(31, 36))])

    # outer lip contour: closed loop from the image-left corner (dlib 48) along the upper lip
    # to dlib 54, back along the lower lip. Upper: 48 49 + 50 51 52 + 53 54 with one extra
    # point half way between each corner and 49/53 (7 upper points between the corners);
    # lower: 55..59 (5 points).
    def mid(a, b):
        p = mesh.dijkstra_path(a, b)
        return resample(mesh, p, (0.5,))[0]
    c_r, c_l = lm[48], lm[54]
    up = [c_r, mid(c_r, lm[49])] + [lm[k] for k in range(49, 54)] + [mid(lm[53], c_l), c_l]
    outer = [(c_r, "corner_right", "dlib 48")]
    outer += [(v, "upper_%d" % k, "") for k, v in enumerate(up[1:-1], 1)]
    outer += [(c_l, "corner_left", "dlib 54")]
    outer += [(lm[k], "lower_%d" % (60 - k), "dlib %d" % k) for k in range(55, 60)]  # lower_5 .. lower_1
    for i, (v, nm, note) in enumerate(outer):
        if v in lm and not note:
            outer[i] = (v, nm, "dlib %d" % lm.index(v))
    lipreg = lambda nm: "lower_lip" if nm.startswith("lower") else "upper_lip"
    add("lip_outer", None, 1, outer, lipreg)

    # inner lip line: contact rings around the mouth hole
    d = mesh.ring_dist(mouth, 12)
    ku, kl = d[lm[62]], d[lm[66]]
    # label vertices near the mouth as upper/lower lip by the hole arc they are closest to
    mx = [V[v][0] for v in mouth]
    cr = mouth[mx.index(min(mx))]
    cl = mouth[mx.index(max(mx))]
    i, j = mouth.index(cr), mouth.index(cl)
    n = len(mouth)
    a1 = [mouth[(i + k) % n] for k in range((j - i) % n + 1)]
    a2 = [mouth[(j + k) % n] for k in range((i - j) % n + 1)]
    if sum(V[v][1] for v in a1) / len(a1) < sum(V[v][1] for v in a2) / len(a2):
        a1, a2 = a2, a1
    du = mesh.ring_dist(set(a1) - {cr, cl}, 14)
    dl = mesh.ring_dist(set(a2) - {cr, cl}, 14)
    ic_r, ic_l = lm[60], lm[64]
    uring = sorted((v for v, k in d.items() if k == ku and du.get(v, 99) < dl.get(v, 99)
                    and V[ic_r][0] < V[v][0] < V[ic_l][0]), key=lambda v: V[v][0])
    lring = sorted((v for v, k in d.items() if k == kl and dl.get(v, 99) < du.get(v, 99)
                    and V[ic_r][0] < V[v][0] < V[ic_l][0]), key=lambda v: V[v][0])
    fr = [k / 6 for k in range(1, 6)]
    iu = resample(mesh, [ic_r] + uring + [ic_l], fr)
    il = resample(mesh, [ic_r] + lring + [ic_l], fr)
    inner = [(ic_r, "corner_right", "dlib 60")]
    inner += [(v, "upper_%d" % (k + 1), "") for k, v in enumerate(iu)]
    inner += [(ic_l, "corner_left", "dlib 64")]
    inner += [(v, "lower_%d" % (5 - k), "") for k, v in enumerate(il[::-1])]
    for i2, (v, nm, note) in enumerate(inner):
        if v in lm and not note:
            inner[i2] = (v, nm, "dlib %d" % lm.index(v))
    add("lip_inner", None, 1, inner, lipreg)
    return rows


# ----------------------------------------------------------------------------- markers
# (name, region, x, y) targets on the subject's left (+x) half; x == 0 -> midline marker.
MARKER_TARGETS = [
    # forehead
    ("forehead_top", "forehead", 0.0, 10.6),
    ("forehead_mid", "forehead", 0.0, 8.4),
    ("glabella", "forehead", 0.0, 6.3),
    ("forehead_top", "forehead", 2.6, 10.4),
    ("forehead_top_out", "forehead", 5.0, 9.6),
    ("forehead_mid", "forehead", 1.7, 8.3),
    ("forehead_mid_out", "forehead", 4.0, 8.2),
    ("temple", "forehead", 7.0, 5.4),
    # brows
    ("brow_inner", "brow", 1.5, 5.6),
    ("brow_mid", "brow", 3.1, 5.85),
    ("brow_outer", "brow", 4.7, 5.45),
    # around the eyes
    ("upper_lid", "eye", 3.2, 4.75),
    ("eye_inner", "eye", 1.35, 3.2),
    ("eye_outer", "eye", 5.3, 3.5),
    ("lower_lid_inner", "eye", 2.3, 2.35),
    ("lower_lid_mid", "eye", 3.4, 2.25),
    ("lower_lid_outer", "eye", 4.5, 2.55),
    # nose
    ("nose_bridge", "nose", 0.0, 3.7),
    ("nose_mid", "nose", 0.0, 2.0),
    ("nose_tip", "nose", 0.0, 0.4),
    ("nose_side", "nose", 0.85, 2.2),
    ("nose_ala", "nose", 1.55, -0.2),
    # cheeks
    ("cheek_upper_inner", "cheek", 2.4, 1.0),
    ("cheek_upper_mid", "cheek", 3.9, 1.2),
    ("cheek_upper_outer", "cheek", 5.5, 1.8),
    ("cheek_nasolabial", "cheek", 2.2, -1.2),
    ("cheek_mid_inner", "cheek", 3.3, -0.3),
    ("cheek_mid", "cheek", 4.8, -0.2),
    ("cheek_mid_outer", "cheek", 6.3, 0.2),
    ("cheek_lower_inner", "cheek", 3.4, -2.3),
    ("cheek_lower_mid", "cheek", 4.8, -2.0),
    ("cheek_lower_outer", "cheek", 6.0, -1.5),
    ("cheek_mouth", "cheek", 3.4, -3.8),
    # lips (around the vermilion border, just outside the portrait's outer contour) + philtrum
    ("upper_lip", "lip", 0.0, -2.3),
    ("lower_lip", "lip", 0.0, -4.55),
    ("philtrum_side", "lip", 0.75, -2.0),
    ("upper_lip_side", "lip", 1.6, -2.55),
    ("lip_corner", "lip", 2.8, -3.55),
    ("lower_lip_side", "lip", 1.0, -4.5),
    ("lower_lip_outer", "lip", 1.95, -4.2),
    # chin
    ("chin_upper", "chin", 0.0, -5.5),
    ("chin", "chin", 0.0, -6.6),
    ("chin_side", "chin", 1.5, -5.6),
    ("chin_lower_side", "chin", 1.6, -7.0),
    ("chin_outer", "chin", 3.0, -5.5),
    # jaw line (ICT's dlib jaw landmark vertices 12 / 11 / 13 and two more)
    ("jaw_1", "jaw", None, 14),
    ("jaw_2", "jaw", None, 13),
    ("jaw_3", "jaw", None, 12),
    ("jaw_4", "jaw", None, 11),
    ("jaw_5", "jaw", None, 10),
]
STABLE_MAX_DISP = 0.2  # cm, max displacement over all expression shapes at weight 1


def build_markers(mesh, lm, exclude):
    V = mesh.V
    snapper = Snapper(mesh, exclude)
    rows = []  # (name, vertex, region)
    mids, lefts = [], []
    for name, reg, x, y in MARKER_TARGETS:
        if x is None:
            v = lm[y]
        else:
            v = snapper.snap((x, y))
        if x == 0.0:
            mids.append((name, v, reg))
        else:
            lefts.append((name, v, reg))
    for name, v, reg in mids:
        rows.append((name, v, reg, None))
    for name, v, reg in lefts:
        rows.append((name + "_right", mirror_vertex(mesh, v), reg, len(rows) + len(lefts)))
    base = len(rows)
    for k, (name, v, reg) in enumerate(lefts):
        rows.append((name + "_left", v, reg, base - len(lefts) + k))
    return rows


# ----------------------------------------------------------------------------- drawing
class Canvas:
    """Tiny vector canvas: writes SVG, renders PNG with ImageMagick (via its own MVG
    format when this ImageMagick has no SVG reader)."""

    def __init__(self, x0, x1, y0, y1, W=1000):
        self.x0, self.y1, self.s = x0, y1, W / (x1 - x0)
        self.W, self.H = W, int(round((y1 - y0) * self.s))
        self.items = []

    def T(self, p):
        return ((p[0] - self.x0) * self.s, (self.y1 - p[1]) * self.s)

    def line(self, a, b, color, w=1.0):
        self.items.append(("line", self.T(a), self.T(b), color, w))

    def poly(self, pts, color, w=1.0, closed=False):
        self.items.append(("poly", [self.T(p) for p in pts], color, w, closed))

    def circle(self, p, r, color):
        self.items.append(("circle", self.T(p), r, color))

    def cross(self, p, r, color, w=1.0):
        x, y = self.T(p)
        self.items.append(("rline", (x - r, y - r), (x + r, y + r), color, w))
        self.items.append(("rline", (x - r, y + r), (x + r, y - r), color, w))

    def text(self, xy, t, color, size=12):
        self.items.append(("text", xy, t, color, size))

    def svg(self):
        o = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d">' % (self.W, self.H),
             '<rect width="100%" height="100%" fill="white"/>']
        for it in self.items:
            if it[0] in ("line", "rline"):
                o.append('<line x1="%.1f" y1="%.1f" x2="%.1f" y2="%.1f" stroke="%s" stroke-width="%g"/>'
                         % (it[1] + it[2] + (it[3], it[4])))
            elif it[0] == "poly":
                tag = "polygon" if it[4] else "polyline"
                o.append('<%s points="%s" fill="none" stroke="%s" stroke-width="%g" stroke-linejoin="round"/>'
                         % (tag, " ".join("%.1f,%.1f" % p for p in it[1]), it[2], it[3]))
            elif it[0] == "circle":
                o.append('<circle cx="%.1f" cy="%.1f" r="%g" fill="%s"/>' % (it[1] + (it[2], it[3])))
            elif it[0] == "text":
                o.append('<text x="%.1f" y="%.1f" font-family="DejaVu Sans" font-size="%g" fill="%s">%s</text>'
                         % (it[1] + (it[4], it[3], it[2])))
        return "\n".join(o + ["</svg>"]) + "\n"

    def mvg(self):
        o = ["viewbox 0 0 %d %d" % (self.W, self.H), "fill white", "rectangle 0,0 %d,%d" % (self.W, self.H),
             "font 'DejaVu-Sans'"]
        for it in self.items:
            o.append("push graphic-context")
            if it[0] in ("line", "rline"):
                o += ['stroke "%s"' % it[3], "stroke-width %g" % it[4], "line %.1f,%.1f %.1f,%.1f" % (it[1] + it[2])]
            elif it[0] == "poly":
                o += ["fill none", 'stroke "%s"' % it[2], "stroke-width %g" % it[3], "stroke-linejoin round",
                      "%s %s" % ("polygon" if it[4] else "polyline", " ".join("%.1f,%.1f" % p for p in it[1]))]
            elif it[0] == "circle":
                x, y = it[1]
                o += ['fill "%s"' % it[3], "stroke none", "circle %.1f,%.1f %.1f,%.1f" % (x, y, x + it[2], y)]
            elif it[0] == "text":
                o += ['fill "%s"' % it[3], "stroke none", "font-size %g" % it[4],
                      "text %.1f,%.1f '%s'" % (it[1] + (it[2],))]
            o.append("pop graphic-context")
        return "\n".join(o) + "\n"

    def write_png(self, path):
        import tempfile
        with tempfile.TemporaryDirectory() as td:
            svg = os.path.join(td, "img.svg")
            with open(svg, "w") as f:
                f.write(self.svg())
            r = subprocess.run(["convert", svg, "-strip", path], capture_output=True)
            if r.returncode != 0 or not os.path.exists(path):
                mvg = os.path.join(td, "img.mvg")
                with open(mvg, "w") as f:
                    f.write(self.mvg())
                subprocess.run(["convert", "mvg:" + mvg, "-strip", "-define", "png:exclude-chunks=date,time",
                                path], check=True)


REGION_COLORS = {"left_eye": "#1f77b4", "right_eye": "#17becf", "left_brow": "#8c564b",
                 "right_brow": "#bcbd22", "nose": "#2ca02c", "upper_lip": "#d62728", "lower_lip": "#e377c2"}


def draw(mesh, P, portrait, markers, path, title):
    c = Canvas(-9.5, 9.5, -9.5, 12.8, W=950)
    V = P
    for a, b in mesh.bedges:
        c.line(V[a], V[b], "#bbbbbb", 1.0)
    curves = []
    for r in portrait:
        if not curves or curves[-1][0] != r["curve"]:
            curves.append((r["curve"], r["closed"], r["region"], []))
        curves[-1][3].append(r)
    for name, closed, _, rs in curves:
        pts = [V[r["vertex"]] for r in rs]
        # colour each segment by the region of its first point
        segs = list(zip(rs, rs[1:])) + ([(rs[-1], rs[0])] if closed else [])
        for a, b in segs:
            c.line(V[a["vertex"]], V[b["vertex"]], REGION_COLORS[a["region"]], 2.0)
    for r in portrait:
        c.circle(V[r["vertex"]], 3.0, REGION_COLORS[r["region"]])
    for m in markers:
        c.cross(V[m["vertex"]], 4, "#ff7f0e" if m["stable"] else "#555555", 1.5)
    c.text((10, 20), title, "black", 14)
    y = 40
    for reg, col in REGION_COLORS.items():
        c.text((10, y), reg, col, 12)
        y += 16
    c.text((10, y), "x  marker", "#555555", 12)
    c.text((10, y + 16), "x  stable marker", "#ff7f0e", 12)
    c.write_png(path)


# ----------------------------------------------------------------------------- main
def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=os.path.join(REPO, "data", "ICT-FaceKit", "FaceXModel"))
    ap.add_argument("--check-png", default=None)
    args = ap.parse_args()
    D = args.data
    lm = json.load(open(os.path.join(D, "vertex_indices.json")))["idx_to_landmark_verts"]
    exprs = json.load(open(os.path.join(D, "vertex_indices.json")))["expressions"]
    V, F = load_obj(os.path.join(D, "generic_neutral_mesh.obj.gz"), faces=True)
    mesh = Mesh(V, F)

    def shape(name):
        return load_obj(os.path.join(D, name + ".obj.gz"), nverts=NFACE_VERTS)

    # ---- portrait
    prow = build_portrait(mesh, lm)
    assert len(prow) == 71, len(prow)
    verts = [r[1] for r in prow]
    assert len(set(verts)) == 71, "duplicate portrait vertex"
    portrait = []
    for i, (name, v, reg, curve, closed, note) in enumerate(prow):
        portrait.append(dict(index=i, name=name, vertex=v, region=reg, curve=curve, closed=closed, note=note))
    mirr_err = 0.0
    for r in portrait:
        x, y, _ = V[r["vertex"]]
        j = min(range(71), key=lambda k: (dist2(V[portrait[k]["vertex"]], (-x, y)), k))
        r["mirror"] = j
        mirr_err = max(mirr_err, dist2(V[portrait[j]["vertex"]], (-x, y)))
    for r in portrait:
        assert portrait[r["mirror"]]["mirror"] == r["index"]
        assert r["vertex"] < NFACE_VERTS

    # ---- markers
    mrow = build_markers(mesh, lm, set(verts))
    assert len(mrow) == 90, len(mrow)
    assert len(set(r[1] for r in mrow)) == 90, "duplicate marker vertex"
    markers = [dict(index=i, name=n, vertex=v, region=reg, mirror=(mi if mi is not None else i))
               for i, (n, v, reg, mi) in enumerate(mrow)]
    mmirr_err = 0.0
    for m in markers:
        x, y, z = V[m["vertex"]]
        mmirr_err = max(mmirr_err, dist3(V[markers[m["mirror"]]["vertex"]], (-x, y, z)))
    # stability over all expression shapes
    shapes = {e: shape(e) for e in exprs}
    maxdisp = []
    for m in markers:
        v = m["vertex"]
        maxdisp.append(max(dist3(shapes[e][v], V[v]) for e in exprs))
    for m, d in zip(markers, maxdisp):
        m["maxdisp"] = d
    # stable = forehead / temple / nose markers that move at most STABLE_MAX_DISP cm in every
    # expression shape (decided per mirror pair, so the set stays symmetric)
    for m in markers:
        d = max(m["maxdisp"], markers[m["mirror"]]["maxdisp"])
        m["stable"] = 1 if m["region"] in ("forehead", "nose") and d <= STABLE_MAX_DISP else 0
    stable_max = max(m["maxdisp"] for m in markers if m["stable"])
    nonstable_min = min(m["maxdisp"] for m in markers if not m["stable"])

    # ---- expression checks
    jaw = shapes["jawOpen"]
    def gap(P, curve, a, b):
        ids = {r["name"]: r["vertex"] for r in portrait}
        return P[ids[curve + "_" + a]][1] - P[ids[curve + "_" + b]][1]
    checks = []
    for k in range(1, 6):
        g0 = gap(V, "lip_inner", "upper_%d" % k, "lower_%d" % k)
        g1 = gap(jaw, "lip_inner", "upper_%d" % k, "lower_%d" % k)
        checks.append(("inner lip %d gap neutral %.2f cm -> jawOpen %.2f cm" % (k, g0, g1), g1 > g0 + 0.5))
    for side, blink in (("left", shapes["eyeBlink_L"]), ("right", shapes["eyeBlink_R"])):
        for k in range(1, 5):
            g0 = gap(V, "eye_" + side, "upper_%d" % k, "lower_%d" % k)
            g1 = gap(blink, "eye_" + side, "upper_%d" % k, "lower_%d" % k)
            checks.append(("%s eye %d gap neutral %.2f cm -> eyeBlink_%s %.2f cm" % (side, k, g0, side[0].upper(), g1),
                           abs(g1) < 0.3 * g0))
    for msg, ok in checks:
        print(("ok   " if ok else "FAIL ") + msg)
    if not all(ok for _, ok in checks):
        sys.exit("expression checks failed")

    # ---- write
    os.makedirs(os.path.join(REPO, "layouts"), exist_ok=True)
    counts = defaultdict(int)
    for r in portrait:
        counts[r["region"]] += 1
    with open(os.path.join(REPO, "layouts", "portrait.csv"), "w") as f:
        f.write("""# mien portrait layout: 71 portrait control points on the ICT-FaceKit generic neutral mesh.
# Generated by scripts/make-layouts.py (do not edit by hand; rerun the script).
# Columns:
#   index   row number 0..70; a portrait vector is x0,y0,...,x70,y70 in this order
#   name    curve + point name
#   vertex  vertex id in the face kit's vertex order (all in the face region 0..9408)
#   region  left_eye|left_brow|right_eye|right_brow|nose|upper_lip|lower_lip
#           (left = subject's left = +x = image right); mouth corners are upper_lip
#   curve   polyline the point belongs to; a curve's rows are consecutive, in drawing order
#   closed  1 if the curve is a closed loop (last point joins the first), else 0
#   mirror  index of the mirrored point across x=0 (itself on the midline);
#           max |mirror(x,y) - (-x,y)| on the neutral mesh = %.4f cm
# Curves:
#   brow_*      closed outline, 8 points: lower edge from the inner end (lower_0) outward
#               (lower_1, lower_2) to the tail, then upper edge from outer (upper_3) back to the
#               inner end (upper_0). The upper edge follows ICT's dlib brow landmarks (17-21,
#               22-26); the mesh has no brow geometry, so the lower edge is that line offset
#               0.9*sqrt(1-t) cm downward (t = 0 at the inner end, 1 at the tail).
#   eye_*       closed, 10 points: inner corner, upper lid inner->outer (4), outer corner,
#               lower lid outer->inner (4); on the front edge of the lid margin (ring 2 around
#               the face region's eye hole), equal arc length between the corners.
#   nose_bridge open, 4 midline points from between the eyes down to the tip (dlib 27-30).
#   nose_base   open, 5 points along the nostril base, image left -> right (dlib 31-35).
#   lip_outer   closed, 14 points on the vermilion border (ICT's dlib 48-59 plus one point half
#               way between each corner and dlib 49/53): corner_right (image left, dlib 48),
#               upper lip image left -> right (upper_1..upper_7; cupid's bow peaks upper_3 and
#               upper_5, centre upper_4), corner_left (dlib 54), lower lip image right -> left
#               (lower_5..lower_1, centre lower_3).
#   lip_inner   closed, 12 points on the lips' contact line (the rings around the mouth hole
#               through dlib 62 / 66): corner_right (dlib 60), upper lip image left -> right
#               (upper_1..upper_5), corner_left (dlib 64), lower lip image right -> left
#               (lower_5..lower_1; lower_k lies under upper_k).
#   Names: eye lower_k lies under upper_k; numbering runs from the inner corner (eyes) or
#   from image left (lips).
# Counts: %s
index,name,vertex,region,curve,closed,mirror
""" % (mirr_err, ", ".join("%s %d" % (k, counts[k]) for k in
                              ("left_brow", "right_brow", "left_eye", "right_eye", "nose", "upper_lip", "lower_lip"))))
        for r in portrait:
            f.write("%d,%s,%d,%s,%s,%d,%d\n" % (r["index"], r["name"], r["vertex"], r["region"], r["curve"],
                                                r["closed"], r["mirror"]))
    mcounts = defaultdict(int)
    for m in markers:
        mcounts[m["region"]] += 1
    with open(os.path.join(REPO, "layouts", "markers.csv"), "w") as f:
        f.write("""# mien virtual mocap marker layout: 90 markers on the ICT-FaceKit generic neutral mesh.
# Generated by scripts/make-layouts.py (do not edit by hand; rerun the script).
# Columns:
#   index   row number 0..89; a marker frame is the 90 markers' 3D positions in this order
#   name    marker name (_left = subject's left = +x, _right = -x, no suffix = midline)
#   vertex  vertex id in the face kit's vertex order (all in the face region 0..9408)
#   region  forehead|brow|eye|nose|cheek|lip|chin|jaw
#   stable  1 = barely moves with expressions: forehead/temple/nose markers (and their
#           mirrors) whose max displacement over all %d expression shapes at weight 1 is
#           <= %.2f cm; use these for rigid head-motion alignment. Max displacement of a
#           stable marker: %.3f cm (smallest max displacement of a non-stable one: %.3f cm)
#   mirror  index of the mirrored marker across x=0 (itself on the midline);
#           max |mirror - (-x,y,z)| on the neutral mesh = %.4f cm
# Placement: a typical optical facial-mocap set, left half + midline targets snapped to the
# frontmost vertex (not on the eyelid margin or inner lips), right half mirrored.
# Counts: %s
index,name,vertex,region,stable,mirror
""" % (len(exprs), STABLE_MAX_DISP, stable_max, nonstable_min, mmirr_err,
       ", ".join("%s %d" % (k, mcounts[k]) for k in ("forehead", "brow", "eye", "nose", "cheek", "lip", "chin", "jaw"))))
        for m in markers:
            f.write("%d,%s,%d,%s,%d,%d\n" % (m["index"], m["name"], m["vertex"], m["region"], m["stable"], m["mirror"]))

    os.makedirs(os.path.join(REPO, "docs", "images"), exist_ok=True)
    draw(mesh, V, portrait, markers, os.path.join(REPO, "docs", "images", "layout-neutral.png"),
         "ICT neutral: 71 portrait points, 90 markers")
    if args.check_png:
        sm_l, sm_r = shapes["mouthSmile_L"], shapes["mouthSmile_R"]
        P = [tuple(V[i][k] + 0.6 * (jaw[i][k] - V[i][k]) + 0.7 * (sm_l[i][k] - V[i][k]) +
                   0.7 * (sm_r[i][k] - V[i][k]) for k in range(3)) for i in range(NFACE_VERTS)]
        draw(mesh, P, portrait, markers, args.check_png, "jawOpen 0.6 + mouthSmile_L/R 0.7")

    print("portrait: %d points, %s; mirror error max %.4f cm" % (len(portrait), dict(counts), mirr_err))
    print("markers: %d, %s; mirror error max %.4f cm" % (len(markers), dict(mcounts), mmirr_err))
    print("stable markers: %d, max displacement %.3f cm; non-stable min of max displacement %.3f cm"
          % (sum(m["stable"] for m in markers), stable_max, nonstable_min))
    for m in sorted(markers, key=lambda m: m["maxdisp"])[:16]:
        print("   %-24s stable=%d maxdisp %.3f" % (m["name"], m["stable"], m["maxdisp"]))


if __name__ == "__main__":
    main()
