"""PQS paper mode in Python and NumPy, from detections to the belief.

A reference implementation of the step `pqs.Filter` takes in paper mode: perception
(detections -> relation codes, with the total-occlusion memory), PP over the rules' codes, the
image model and the Bayes update, then the prediction. It uses only what the package exports
(`Map.footprints`, `.pairs`, `.tolerances`, `.intrinsics`, `Filter.transition_matrix`,
`.image_model`, `.rule_codes`). The tests check it gives the same codes and beliefs;
benches/python_filter.py times it against `pqs.Filter`.

Relation codes are those of `Filter.rule_codes`: slot 3p the occlusion code (0 DC, 1 EC,
2 + rcc + 6·[front is the second]), 3p+1 Left/Right/NonLeftRight = 0/1/2, 3p+2
Closer/Further/NonCloserFurther = 0/1/2; -2 where the frame cannot tell.
"""

import math

import numpy as np

FIRST, SECOND = 0, 1
# RCC8, in roc-core's order.
DC, EC, PO, TPP, NTPP, TPPI, NTPPI, EQ = range(8)
_OVERLAP_CODE = {PO: 0, TPP: 1, NTPP: 2, TPPI: 3, EQ: 4, NTPPI: 5, DC: 0, EC: 0}
LEFT, RIGHT, NON_LEFT_RIGHT = 0, 1, 2
CLOSER, FURTHER, NON_CLOSER_FURTHER = 0, 1, 2


def occludes(front, rcc):
    """The code of an occlusion with occluder `front`."""
    return 2 + _OVERLAP_CODE[rcc] + (6 if front == SECOND else 0)


def _cmp(u, v, tol):
    return -1 if u < v - tol else (1 if u > v + tol else 0)


def rcc8(a0, a1, b0, b1, tol):
    """RCC8 of two intervals, endpoints within `tol` equal."""
    gap = max(a0, b0) - min(a1, b1)
    if gap > tol:
        return DC
    if gap >= -tol:
        return EC
    lo, hi = _cmp(a0, b0, tol), _cmp(a1, b1, tol)
    if lo == 0 and hi == 0:
        return EQ
    if lo == 1 and hi == -1:
        return NTPP
    if (lo, hi) in ((0, -1), (1, 0)):
        return TPP
    if lo == -1 and hi == 1:
        return NTPPI
    if (lo, hi) in ((0, 1), (-1, 0)):
        return TPPI
    return PO


def caliper_widths(v):
    """Narrowest and widest extent of a convex polygon (an (k, 2) array)."""
    v = np.asarray(v, dtype=np.float64)
    narrow, wide = math.inf, 0.0
    for k in range(len(v)):
        e = v[(k + 1) % len(v)] - v[k]
        n = math.hypot(e[0], e[1])
        if n == 0.0:
            continue
        for direction, is_normal in ((np.array([-e[1], e[0]]) / n, True), (e / n, False)):
            t = v @ direction
            span = t.max() - t.min()
            if is_normal:
                narrow = min(narrow, span)
            else:
                wide = max(wide, span)
    d = v[:, None, :] - v[None, :, :]
    wide = max(wide, float(np.sqrt((d**2).sum(axis=2)).max()))
    return narrow, wide


class Seen:
    """A landmark as one frame shows it."""

    __slots__ = ("lo", "hi", "bearing", "distance", "centred", "cut_left", "cut_right")

    def __init__(self, lo, hi, bearing, distance, centred, cut_left, cut_right):
        self.lo, self.hi, self.bearing, self.distance = lo, hi, bearing, distance
        self.centred, self.cut_left, self.cut_right = centred, cut_left, cut_right


class Perceiver:
    """Detections -> relation codes, with the memory total occlusion needs."""

    def __init__(self, m):
        self.ids = [l["id"] for l in m.landmarks]
        self.pairs = m.pairs
        self.widths = [caliper_widths(f) for f in m.footprints]
        self.tau, self.delta = m.tolerances
        self.k = dict(m.intrinsics)
        self.clear_memory()

    def clear_memory(self):
        self.last_seen = [None] * len(self.ids)
        self.last_occluder = [None] * len(self.pairs)
        self.total = [None] * len(self.pairs)

    def angle(self, u):
        return math.atan((self.k["cx"] - u) / self.k["fx"])

    def visible(self, detections):
        w, h = float(self.k["width"]), float(self.k["height"])
        best = [None] * len(self.ids)
        for d in detections:
            try:
                i = self.ids.index(d["landmark"])
            except ValueError:
                continue
            u_min, v_min, u_max, v_max = d["bbox"]
            if not all(map(math.isfinite, (u_min, u_max, v_min, v_max))) or u_max < u_min or v_max < v_min:
                continue
            if u_max <= 0.0 or u_min >= w or v_max <= 0.0 or v_min >= h:
                continue
            u0, u1 = max(u_min, 0.0), min(u_max, w)
            lo, hi = self.angle(u1), self.angle(u0)
            c = d.get("center")
            if c is not None and not (all(map(math.isfinite, c)) and c[2] > 0.0):
                c = None
            if c is not None:
                bearing, distance = math.atan2(-c[0], c[2]), math.sqrt(c[0] * c[0] + c[2] * c[2])
            else:
                bearing, distance = 0.5 * (lo + hi), None
            seen = Seen(lo, hi, bearing, distance, c is not None, u0 <= 1.0, u1 >= w - 1.0)
            score = d.get("score", 1.0)
            score = score if score is not None and math.isfinite(score) else 0.0
            if best[i] is None or score > best[i][0]:
                best[i] = (score, seen)
        return [b[1] if b is not None else None for b in best]

    def expected_width(self, i, s):
        if s.distance is None:
            return None
        wn, ww = self.widths[i]
        d = s.distance
        ang = lambda w: 2.0 * math.atan(0.5 * w / max(d, 0.5 * w + 1e-3))
        return ang(wn), ang(ww)

    @staticmethod
    def facing_extent(s, towards_left, width):
        if s.centred:
            return (s.hi - s.bearing if towards_left else s.bearing - s.lo), 0.5 * width
        return s.hi - s.lo, width

    def truncated(self, i, s, towards_left):
        if (towards_left and s.cut_left) or (not towards_left and s.cut_right):
            return False
        ew = self.expected_width(i, s)
        if ew is None:
            return False
        seen, expected = self.facing_extent(s, towards_left, ew[0])
        return seen < expected - self.tau

    def whole(self, i, s, towards_left):
        ew = self.expected_width(i, s)
        if ew is None:
            return True
        seen, expected = self.facing_extent(s, towards_left, ew[1])
        return seen >= expected - self.tau

    def overlap(self, x, a, y, b, gap):
        """(code, front) of a touching or overlapping pair."""
        tau = self.tau
        x_faces_left = 0.5 * (b.lo + b.hi) > 0.5 * (a.lo + a.hi)
        tx = self.truncated(x, a, x_faces_left)
        ty = self.truncated(y, b, not x_faces_left)
        if a.distance is not None and b.distance is not None and abs(a.distance - b.distance) > self.delta:
            front = FIRST if a.distance < b.distance else SECOND
        elif not tx and ty:
            front = FIRST
        elif tx and not ty:
            front = SECOND
        elif gap >= -tau:
            return 1, None
        else:
            front = FIRST if a.hi - a.lo >= b.hi - b.lo else SECOND
        if front == FIRST:
            f, bi, back, back_truncated, to_left = a, y, b, ty, not x_faces_left
        else:
            f, bi, back, back_truncated, to_left = b, x, a, tx, x_faces_left
        if gap >= -tau and self.whole(bi, back, to_left):
            return 1, None
        lo, hi = back.lo, back.hi
        inside = f.lo >= lo - tau and f.hi <= hi + tau
        ew = self.expected_width(bi, back) if back_truncated and not inside else None
        if ew is not None:
            half = 0.25 * (ew[0] + ew[1])
            if to_left:
                hi = max(hi, back.bearing + half if back.centred else lo + 2.0 * half)
            else:
                lo = min(lo, back.bearing - half if back.centred else hi - 2.0 * half)
        r = rcc8(f.lo, f.hi, lo, hi, tau)
        if r in (DC, EC):
            r = PO
        return occludes(front, r), front

    def relate(self, x, a, y, b):
        """(occlusion code, front, side, depth) of a pair both seen."""
        tau = self.tau
        s = a.bearing - b.bearing
        side = LEFT if s > tau else (RIGHT if s < -tau else NON_LEFT_RIGHT)
        depth = -2
        if a.distance is not None and b.distance is not None:
            da, db = a.distance, b.distance
            depth = CLOSER if da < db - self.delta else (FURTHER if da > db + self.delta else NON_CLOSER_FURTHER)
        gap = max(a.lo, b.lo) - min(a.hi, b.hi)
        code, front = (0, None) if gap > tau else self.overlap(x, a, y, b, gap)
        return code, front, side, depth

    def perceive(self, detections):
        """One frame: the relation codes, an int16 array of 3 per pair."""
        seen = self.visible(detections)
        codes = np.full(3 * len(self.pairs), -2, dtype=np.int16)
        for k, (x, y) in enumerate(self.pairs):
            a, b = seen[x], seen[y]
            if a is not None and b is not None:
                code, front, side, depth = self.relate(x, a, y, b)
                self.last_occluder[k] = front
                self.total[k] = None
                codes[3 * k : 3 * k + 3] = (code, side, depth)
            elif a is not None or b is not None:
                shown, visible, hidden = (a, FIRST, y) if a is not None else (b, SECOND, x)
                h = self.last_seen[hidden]
                vanished = (
                    self.last_occluder[k] == visible
                    and h is not None
                    and h.lo >= shown.lo - 3.0 * self.tau
                    and h.hi <= shown.hi + 3.0 * self.tau
                )
                if vanished or self.total[k] == visible:
                    self.total[k] = visible
                    codes[3 * k] = occludes(visible, NTPPI)
                    codes[3 * k + 2] = CLOSER if visible == FIRST else FURTHER
                self.last_occluder[k] = None
            else:
                self.total[k] = None
                self.last_occluder[k] = None
        self.last_seen = seen
        return codes


class NumpyPQS:
    """Paper-mode PQS on exported matrices: ``update(codes)`` then ``predict()``."""

    def __init__(self, transition, image, rules):
        self.transition = np.ascontiguousarray(transition, dtype=np.float64)
        self.image = np.ascontiguousarray(image, dtype=np.float64)
        self.rules = np.asarray(rules)
        self.rule_len = (self.rules != -1).sum(axis=1)
        n = self.transition.shape[0]
        self.belief = np.full(n, 1.0 / n)

    def evidence(self, codes):
        """PP (Algorithm 2): the tie set of the highest Φ, or None."""
        if not (codes != -2).any():
            return None
        hits = (self.rules == codes).sum(axis=1)
        phi = np.where(self.rule_len > 0, hits / np.maximum(self.rule_len, 1), 0.0)
        best = phi.max()
        if best <= 1e-12:
            return None
        return np.flatnonzero(np.abs(phi - best) <= 1e-12)

    def update(self, codes):
        """Measurement update with one frame's relation codes."""
        ties = self.evidence(codes)
        if ties is None:
            return
        if len(ties) == 1:
            likelihood = self.image[ties[0]]
        else:
            likelihood = self.image[ties].mean(axis=0)
        posterior = self.belief * likelihood
        total = posterior.sum()
        if np.isfinite(total) and total > 1e-250:
            self.belief = posterior / total

    def predict(self):
        """Prediction with the nominal-step transition matrix."""
        b = self.belief @ self.transition
        self.belief = b / b.sum()


class NumpyFilter:
    """The whole paper-mode step from detections: perception, PP, update; then predict."""

    def __init__(self, m, f):
        self.perceiver = Perceiver(m)
        self.pqs = NumpyPQS(f.transition_matrix(), f.image_model(), f.rule_codes())

    @property
    def belief(self):
        return self.pqs.belief

    def update(self, detections):
        self.pqs.update(self.perceiver.perceive(detections))

    def predict(self):
        self.pqs.predict()
