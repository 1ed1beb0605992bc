"""Poincare-section crossings, detected between sample points and refined by cubic Hermite interpolation.

The surface is w_axis = value crossed upward (default dw3 = 0: w3 = w3_eq with w3' > 0).  At each sample
point g = w_axis - value is compared with its value at the previous sample; on a sign change from
negative to non-negative the crossing is located by 60 bisection steps on g(q(s)), where q(s) is the
cubic Hermite interpolant of the positions between the two samples (values q0, q1, derivatives
h v0, h v1; h = sample interval), and the velocities v(s) are interpolated the same way with the
accelerations.  Interpolation error O(h^4): ~1e-7 at h = 0.1.  The shape w and reduced momenta
p = w'/(2w) of the interpolated state are appended to a bounded buffer with an atomic counter:
(trajectory index, time, w1, w2, w3, p1, p2, p3).  When the buffer is full the counter keeps counting,
so the host knows exactly how many crossings were dropped.  Birkhoff coordinates are computed on the
host (engine/poincare.py: exact f64 atan2, which SPIR-V lacks).
"""
import taichi as ti

BISECTIONS = 60
COLUMNS = ("trajectory", "time", "w1", "w2", "w3", "p1", "p2", "p3")


def make_sections(real, axis: int, value: float, capacity: int):
    @ti.func
    def shape(x, xd, prm):
        """w and w' of one triangle from its 6 position and 6 velocity components (general masses)."""
        m1, m2, m3 = 1.0 / prm[0], 1.0 / prm[1], 1.0 / prm[2]
        s1 = ti.sqrt(m1 * m2 / (m1 + m2))
        s2 = ti.sqrt((m1 + m2) * m3 / (m1 + m2 + m3))
        c1, c2 = m1 / (m1 + m2), m2 / (m1 + m2)
        r1 = s1 * ti.Vector([x[0] - x[2], x[1] - x[3]])
        r2 = s2 * ti.Vector([x[4] - c1 * x[0] - c2 * x[2], x[5] - c1 * x[1] - c2 * x[3]])
        d1 = s1 * ti.Vector([xd[0] - xd[2], xd[1] - xd[3]])
        d2 = s2 * ti.Vector([xd[4] - c1 * xd[0] - c2 * xd[2], xd[5] - c1 * xd[1] - c2 * xd[3]])
        w = ti.Vector([0.5 * (r1.dot(r1) - r2.dot(r2)), r1.dot(r2), -(r1[0] * r2[1] - r1[1] * r2[0])])
        wd = ti.Vector([r1.dot(d1) - r2.dot(d2), d1.dot(r2) + r1.dot(d2),
                        -(d1[0] * r2[1] - d1[1] * r2[0] + r1[0] * d2[1] - r1[1] * d2[0])])
        return w, wd

    @ti.func
    def hermite(y0, d0, y1, d1, s, h):
        s2, s3 = s * s, s * s * s
        return (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * d0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * h * d1

    @ti.func
    def check(points: ti.template(), counter: ti.template(), traj, k, qp: ti.template(), vp: ti.template(),
              ap: ti.template(), q: ti.template(), v: ti.template(), a: ti.template(), prm, h, l):
        """Trajectory l of the (6, lanes) local arrays: previous sample (qp, vp, ap), current (q, v, a)."""
        x0 = ti.Vector([qp[r, l] for r in ti.static(range(6))])
        u0 = ti.Vector([vp[r, l] for r in ti.static(range(6))])
        a0 = ti.Vector([ap[r, l] for r in ti.static(range(6))])
        x1 = ti.Vector([q[r, l] for r in ti.static(range(6))])
        u1 = ti.Vector([v[r, l] for r in ti.static(range(6))])
        a1 = ti.Vector([a[r, l] for r in ti.static(range(6))])
        g0 = shape(x0, u0, prm)[0][axis] - value
        g1 = shape(x1, u1, prm)[0][axis] - value
        if g0 < 0 and g1 >= 0:
            lo, hi = ti.cast(0.0, real), ti.cast(1.0, real)
            for _ in range(BISECTIONS):
                mid = 0.5 * (lo + hi)
                gm = shape(hermite(x0, u0, x1, u1, mid, h), u0, prm)[0][axis] - value
                if gm < 0:
                    lo = mid
                else:
                    hi = mid
            s = 0.5 * (lo + hi)
            w, wd = shape(hermite(x0, u0, x1, u1, s, h), hermite(u0, a0, u1, a1, s, h), prm)
            wn = w.norm()
            idx = ti.atomic_add(counter[0], 1)
            if idx < capacity:
                points[idx, 0] = ti.cast(traj, ti.f64)
                points[idx, 1] = (ti.cast(k - 1, ti.f64) + ti.cast(s, ti.f64)) * ti.cast(h, ti.f64)
                for c in ti.static(range(3)):
                    points[idx, 2 + c] = ti.cast(w[c], ti.f64)
                    points[idx, 5 + c] = ti.cast(wd[c] / (2 * wn), ti.f64)

    return check
