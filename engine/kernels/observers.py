"""On-the-fly observers: each accumulates one statistic of theta1 at the kernel's sample points.

An observer owns ``n_columns`` float64 columns of the ensemble's accumulator array, starting at
``offset``; it is inlined into the kernel by ``sample(acc, it, k, th, q)`` where ``k`` is the global
index of the sample point (k = 0 is the initial state, never sampled), ``th`` the lane vector of theta1
and ``q`` the (6, lanes) positions (both passed by reference: local arrays of the kernel).
All sample points of all trajectories are synchronous, so every branch on ``k`` is uniform across lanes.
Host-side meaning of the columns (counts, lags, units) is in :mod:`engine.observables`.

Memory per trajectory is 8 bytes times ``n_columns``, independent of the duration.

Moments are restricted to half-integer orders q (q = n/2), passed as ``twice`` = 2q: |x|^q = sqrt(|x|)^n
needs only sqrt and products, which every arch has in f64 (SPIR-V has no 64-bit pow).

Each observer's configuration, read-back and tables live in :mod:`engine.observables`; this module holds
only their device code.  Observers with state beside the accumulators (the Lyapunov shadow) own the
kernel hooks that load, advance and store it; engine.kernels.advance calls them.
"""
import math

import numpy as np
import taichi as ti

from .readback import host_view


class Drain:
    """The host side of an observer that records more than fits the device between launches (a kept
    series, section crossings): the one protocol the ensemble and the runner speak to all of them.

    ``launch_limit()``: sample points a launch may run before the device buffer could overflow (None:
    no limit); ``drain()``: after every launch, move the launch's records to the host; ``points()``: the
    records so far; ``dropped``: how many were not kept (None where nothing is ever dropped);
    ``restore(points, dropped)``: from a checkpoint."""

    dropped: int | None = None

    def launch_limit(self) -> int | None:
        return None

    def drain(self) -> None:
        raise NotImplementedError

    def points(self):
        raise NotImplementedError

    def restore(self, points, dropped) -> None:
        raise NotImplementedError


@ti.data_oriented
class Observer:
    """Base: column bookkeeping.  Subclasses define ``key``, ``n_columns``, ``sample`` and
    ``initial_columns(start)``: {column (from the observer's offset): initial values per trajectory}
    for the columns that do not start at 0 (``start`` has params, q, v, theta0 and seed of a block of
    the padded ensemble's trajectories, and where the block lies: rows ``first`` .. of ``total``), so no
    full-size host copy of the accumulators is made."""

    offset = 0
    lanes = 1
    needs_drain = False
    """Whether the host moves what it recorded out of the device after every launch: such an observer's
    ``drain(ensemble)`` gives its host side, a :class:`Drain`."""
    has_shadow = False
    records_crossings = False

    def set_moments(self, twice):
        """Orders q of the moment sums, given as ``twice`` = 2q, and the powers of the base that
        accumulate_moments multiplies up (of sqrt|x| if some q is a half-integer, else of |x|)."""
        self.twice = tuple(int(t) for t in twice)
        self.nq = len(self.twice)
        self.half_powers = any(t % 2 for t in self.twice)
        self.powers = self.twice if self.half_powers else tuple(t // 2 for t in self.twice)
        self.max_power = max(self.powers)

    def bind(self, offset: int, lanes: int):
        self.offset, self.lanes = offset, lanes
        return self

    @ti.func
    def accumulate_moments(self, acc: ti.template(), it, l, col, x):
        """acc[col + j] += |x|^(q_j) for the observer's half-integer orders (twice = 2q): powers of
        sqrt|x|, or of |x| itself when every order is an integer (no square root)."""
        s = ti.abs(x)
        if ti.static(self.half_powers):
            s = ti.sqrt(s)
        pw = s
        for n in ti.static(range(1, self.max_power + 1)):
            for j in ti.static(range(self.nq)):
                if ti.static(self.powers[j] == n):
                    acc[it, col + j, l] += pw
            pw *= s


@ti.data_oriented
class SegmentMoments(Observer):
    """The paper's estimator (SI "Calculating the MSD"): theta cut into non-overlapping segments of
    ``segment`` samples, each from its own origin; at every lag l_j (in samples, 0 < l_j < segment) of
    every segment, |theta(t0 + l_j) - theta(t0)|^q is added to column (j, q).

    Columns: the current segment origin, then len(lags) * len(moments) sums.
    """

    def __init__(self, segment: int, lags, twice):
        self.segment = int(segment)
        self.lags = tuple(int(x) for x in lags)
        if not self.lags or any(b <= a for a, b in zip(self.lags, self.lags[1:])) or self.lags[0] < 1 \
                or self.lags[-1] >= self.segment:
            raise ValueError(f"lags must increase strictly within (0, segment={segment}); got {self.lags}")
        self.set_moments(twice)
        self.n_lags = len(self.lags)
        self.n_columns = 1 + self.n_lags * self.nq

    @property
    def key(self):
        return ("segment", self.segment, self.lags, self.twice, self.offset)

    def initial_columns(self, start):
        return {0: start.theta0}

    @ti.func
    def lag_at(self, k):
        """Sample point k's place in its segment and the index of the lag it closes (-1: none)."""
        pos = k % self.segment
        j = -1
        for jj in ti.static(range(self.n_lags)):
            if pos == self.lags[jj]:
                j = jj
        return pos, j

    @ti.func
    def sample(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
        pos, j = self.lag_at(k)
        if j >= 0:
            for l in range(self.lanes):
                self.accumulate_moments(acc, it, l, self.offset + 1 + j * self.nq, th[l] - acc[it, self.offset, l])
        if pos == 0:
            for l in range(self.lanes):
                acc[it, self.offset, l] = th[l]


@ti.data_oriented
class MultiTauMoments(Observer):
    """Overlapping origins on a multiple-tau grid of lags (after Ramirez et al. 2010, J. Chem. Phys. 133,
    154103, and LAMMPS fix ave/correlate/long), with *decimation* instead of block averaging so the
    displacements are exact: level h keeps the last ``p`` values of theta at spacing 2^h; at every
    sample k divisible by 2^h it adds |theta(k) - theta(k - i 2^h)|^q for i = i0(h)..p, where i0(0) = 1
    and i0(h > 0) = p/2 + 1 (smaller lags are already on finer levels).  Lags are thus 1..p, then
    4 per octave (for p = 8) up to p 2^(levels-1), and lag L gets about T / 2^h origins instead of the
    T / segment of :class:`SegmentMoments`.

    Columns: levels * p ring entries, then n_lags * len(moments) sums.
    """

    def __init__(self, p: int, levels: int, twice):
        if p < 2 or p % 2:
            raise ValueError(f"multi-tau ring length p must be even and >= 2; got {p}")
        if levels < 1:
            raise ValueError(f"multi-tau levels must be >= 1; got {levels}")
        self.p, self.levels = int(p), int(levels)
        self.set_moments(twice)
        self.n_lags = self.p + (self.levels - 1) * (self.p // 2)
        self.n_columns = self.levels * self.p + self.n_lags * len(self.twice)

    @property
    def key(self):
        return ("multitau", self.p, self.levels, self.twice, self.offset)

    def initial_columns(self, start):
        return {h * self.p: start.theta0 for h in range(self.levels)}  # theta(0) at ring index 0 of every level

    @ti.func
    def sample(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
        sums = self.offset + self.levels * self.p
        half = self.p // 2
        for h in range(self.levels):
            if k % (1 << h) == 0:
                c = k >> h
                i0 = ti.select(h == 0, 1, half + 1)
                for i in range(i0, self.p + 1):
                    if c >= i:
                        ring = self.offset + h * self.p + (c - i) % self.p
                        lag_index = ti.select(h == 0, i - 1, self.p + (h - 1) * half + i - half - 1)
                        for l in range(self.lanes):
                            self.accumulate_moments(acc, it, l, sums + lag_index * self.nq,
                                                    th[l] - acc[it, ring, l])
                for l in range(self.lanes):
                    acc[it, self.offset + h * self.p + c % self.p, l] = th[l]


@ti.data_oriented
class Bouts(Observer):
    """Bouts of persistent rotation (SI "Calculating the PDF"), in the kernel.

    theta is averaged over consecutive blocks of ``window`` samples (a moving average evaluated once per
    window); the smoothed velocity is the difference of successive block means and a bout ends where its
    sign changes (a zero difference keeps the sign).  Bout lengths are counted in blocks, so bouts are
    resolved at the window (default two mean oscillation periods), and spurious reversals shorter than
    an oscillation period cannot appear.  Completed bout lengths go to a histogram of ``n_bins`` log bins
    (engine.observables.bouts.bout_bin, 4 per octave; longer bouts land in the last bin); the first bout (its start is
    not a reversal) and the running last bout are censored and kept apart.

    Columns: block sum, previous block mean, sign, run length, first-bout length (0 = no reversal
    yet), then the histogram.
    """

    def __init__(self, window: int, n_bins: int):
        self.window, self.n_bins = int(window), int(n_bins)
        if self.window < 1 or self.n_bins < 8:
            raise ValueError(f"bout window must be >= 1 and n_bins >= 8; got {window}, {n_bins}")
        self.n_columns = 5 + self.n_bins

    @property
    def key(self):
        return ("bouts", self.window, self.n_bins, self.offset)

    def initial_columns(self, start):
        return {}

    @ti.func
    def sample(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
        o = self.offset
        for l in range(self.lanes):
            acc[it, o, l] += th[l]
        if k % self.window == 0:
            block = k // self.window
            for l in range(self.lanes):
                mean = acc[it, o, l] / self.window
                acc[it, o, l] = 0.0
                if block >= 2:
                    vel = mean - acc[it, o + 1, l]
                    sign = acc[it, o + 2, l]
                    new = sign
                    if vel > 0:
                        new = 1.0
                    elif vel < 0:
                        new = -1.0
                    if sign == 0.0:
                        acc[it, o + 2, l] = new
                        acc[it, o + 3, l] = 1.0
                    elif new == sign:
                        acc[it, o + 3, l] += 1.0
                    else:
                        run = acc[it, o + 3, l]
                        if acc[it, o + 4, l] == 0.0:
                            acc[it, o + 4, l] = run
                        else:
                            n = ti.cast(run, ti.i32)
                            e = 0
                            while (n >> (e + 1)) > 0:
                                e += 1
                            b = ti.min(4 * e + (((n << 2) >> e) & 3), self.n_bins - 1)
                            acc[it, o + 5 + b, l] += 1.0
                        acc[it, o + 2, l] = new
                        acc[it, o + 3, l] = 1.0
                acc[it, o + 1, l] = mean


@ti.data_oriented
class Composite(Observer):
    """Several kernel parts as one observable's: ``OWN`` columns of its own (none here), then each inner
    part's columns in turn; every inner part samples the theta it is given (this one: theta1 itself).
    With ``stride`` s > 1 the inner parts see every s-th sample point only, as sample k / s: a series
    decimated to s sample intervals (for statistics that need no finer grid, at 1/s of the cost)."""

    OWN = 0

    def __init__(self, inners: tuple, stride: int = 1):
        self.inners = tuple(inners)
        self.stride = int(stride)
        if self.stride < 1:
            raise ValueError(f"stride must be >= 1; got {stride}")
        self.n_columns = self.OWN + sum(k.n_columns for k in self.inners)

    def bind(self, offset: int, lanes: int):
        super().bind(offset, lanes)
        start = offset + self.OWN
        for k in self.inners:
            k.bind(start, lanes)
            start += k.n_columns
        return self

    @property
    def key(self):
        return ("composite", tuple(k.key for k in self.inners), self.stride, self.offset)

    def initial_columns(self, start):
        columns = {}
        for k in self.inners:
            columns.update({k.offset - self.offset + c: v for c, v in k.initial_columns(start).items()})
        return columns

    @ti.func
    def sample_inners(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
        if ti.static(self.stride == 1):
            for inner in ti.static(self.inners):
                inner.sample(acc, it, k, th, q)
        else:
            if k % self.stride == 0:
                for inner in ti.static(self.inners):
                    inner.sample(acc, it, k // self.stride, th, q)

    @ti.func
    def sample(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
        self.sample_inners(acc, it, k, th, q)


@ti.data_oriented
class OriginDisplacements(Observer):
    """theta(a + t) - theta(a) of every trajectory from the point ``age`` a (0: the start) at the lags of the
    multiple-tau grid (``lags``, in samples, in the order of MultiTauMoments' columns: 1..p, then p/2 + 1
    .. p times 2^h for each level h >= 1).

    Columns: theta(a), then one displacement per lag (0 until the run reaches it).  The lag index of
    m = k - a is found by arithmetic, not a scan of the lags: m <= p is lag m - 1; above, m = i 2^h with
    p/2 < i <= p is lag p + (h - 1) p/2 + i - p/2 - 1."""

    def __init__(self, p: int, levels: int, age: int = 0):
        self.p, self.levels, self.age = int(p), int(levels), int(age)
        if self.age < 0:
            raise ValueError(f"age must be >= 0 points; got {age}")
        self.n_lags = self.p + (self.levels - 1) * (self.p // 2)
        self.n_columns = 1 + self.n_lags

    @property
    def key(self):
        return ("origin", self.p, self.levels, self.age, self.offset)

    def initial_columns(self, start):
        return {0: start.theta0} if self.age == 0 else {}

    @ti.func
    def sample(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
        half = self.p // 2
        m = k - self.age
        if ti.static(self.age > 0):
            if m == 0:
                for l in range(self.lanes):
                    acc[it, self.offset, l] = th[l]
        j = -1
        if m >= 1 and m <= self.p:
            j = m - 1
        for h in range(1, self.levels):
            c = m >> h
            if m > 0 and (c << h) == m and c > half and c <= self.p:
                j = self.p + (h - 1) * half + c - half - 1
        if j >= 0:
            for l in range(self.lanes):
                acc[it, self.offset + 1 + j, l] = th[l] - acc[it, self.offset, l]


@ti.data_oriented
class IncrementHistograms(Observer):
    """Histograms of the increments theta(k) - theta(k - L) at a few lags L of a MultiTauMoments grid (read
    from its rings, so this part must sample before the grid writes theta(k) into them), every 2^h points
    at the lag's level h: the time-averaged propagator.  Binning: the speed u = increment / (L x
    ``step``) in ``n_bins`` bins uniform in asinh(u / u0) over |u| <= u_max (relative width ~ 2
    asinh(u_max / u0) / n_bins beyond u0, linear within), plus an underflow and an overflow column.  The
    asinh is taken in f32 (every arch has a 32-bit log; the bin needs no more).

    Columns: per lag, the underflow count, n_bins counts, the overflow count."""

    def __init__(self, grid: "MultiTauMoments", lags, step: float, n_bins: int, u0: float, u_max: float):
        self.grid = grid
        self.lags = tuple((int(i), int(h)) for i, h in lags)  # lag = i 2^h points of the grid, p/2 < i <= p
        self.step, self.n_bins, self.u0, self.u_max = float(step), int(n_bins), float(u0), float(u_max)
        self.half_range = math.asinh(self.u_max / self.u0)
        self.n_columns = len(self.lags) * (self.n_bins + 2)

    @property
    def key(self):
        return ("increments", self.lags, self.step, self.n_bins, self.u0, self.u_max, self.offset, self.grid.key)

    def initial_columns(self, start):
        return {}

    @ti.func
    def sample(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
        p = ti.static(self.grid.p)
        for m in ti.static(range(len(self.lags))):
            i, h = ti.static(self.lags[m])
            c = k >> h
            if (c << h) == k and c >= i:
                ring = self.grid.offset + h * p + (c - i) % p
                base = self.offset + m * (self.n_bins + 2)
                scale = ti.static(1.0 / ((i << h) * self.step * self.u0))
                for l in range(self.lanes):
                    z = ti.cast((th[l] - acc[it, ring, l]) * scale, ti.f32)
                    x = ti.abs(z)
                    a = ti.log(x + ti.sqrt(x * x + 1.0))  # asinh |z|
                    a = ti.select(z < 0, -a, a)
                    b = ti.floor((a + self.half_range) * (self.n_bins / (2.0 * self.half_range)))
                    col = ti.cast(ti.min(ti.max(b, -1.0), ti.cast(self.n_bins, ti.f32)), ti.i32) + 1
                    acc[it, base + col, l] += 1.0


@ti.data_oriented
class GeometricRotation(Composite):
    """The rotation that shape changes alone produce, theta_g(t) = theta1(t) - L integral_0^t dt' / I(t')
    (docs/physics.md, "Angular momentum"), fed to inner observers in place of theta1.

    theta1' = geometric term + L / I(shape) (paper eq. `theta1` with L != 0, I = sum m |r - R|^2), so
    theta_g takes the drift L / I out.  The integral is the trapezoid rule over the sample points (h =
    the sample interval); its error over [0, t] is -(h^2 / 12) (f'(t) - f'(0)) + O(h^4) with f = 1 / I,
    bounded in time, so it does not accumulate into the MSD.  At L = 0 theta_g is theta1 exactly.

    Columns: L (of the initial state: engine.initial.nominal_angular_momentum), the integral of 1 / I so
    far, 1 / I at the previous sample point, theta1(0), then the inner observers' columns in turn.
    ``masses`` are compiled in.
    """

    L, INTEGRAL, PREVIOUS, THETA0 = 0, 1, 2, 3
    OWN = 4

    def __init__(self, inners: tuple, masses, sample_dt: float):
        self.masses = tuple(float(m) for m in masses)
        self.h = float(sample_dt)
        super().__init__(inners)

    @property
    def key(self):
        return ("geometric", self.masses, self.h, tuple(k.key for k in self.inners), self.offset)

    def initial_columns(self, start):
        import numpy as np

        from ..initial import nominal_angular_momentum
        from ..model import moment_of_inertia

        inertia = moment_of_inertia(start.params, start.q)
        with np.errstate(divide="ignore"):
            inverse = np.where(inertia > 0, 1.0 / inertia, 0.0)
        return {self.L: nominal_angular_momentum(start.params, start.q, start.v), self.PREVIOUS: inverse,
                self.THETA0: start.theta0} | super().initial_columns(start)

    @ti.func
    def inverse_inertia(self, q: ti.template(), l):
        """1 / I of lane ``l`` (0 for a lane without a triangle), in f64."""
        m = ti.static(self.masses)
        total = m[0] + m[1] + m[2]
        cx, cy = ti.cast(0.0, ti.f64), ti.cast(0.0, ti.f64)  # f64 whatever the run's default precision
        for i in ti.static(range(3)):
            cx += m[i] * ti.cast(q[2 * i, l], ti.f64)
            cy += m[i] * ti.cast(q[2 * i + 1, l], ti.f64)
        cx, cy = cx / total, cy / total
        inertia = ti.cast(0.0, ti.f64)
        for i in ti.static(range(3)):
            dx = ti.cast(q[2 * i, l], ti.f64) - cx
            dy = ti.cast(q[2 * i + 1, l], ti.f64) - cy
            inertia += m[i] * (dx * dx + dy * dy)
        return ti.select(inertia > 0.0, 1.0 / inertia, ti.cast(0.0, ti.f64))

    @ti.func
    def sample(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
        o = self.offset
        thg = ti.Vector.zero(ti.f64, self.lanes)
        for l in range(self.lanes):
            inverse = self.inverse_inertia(q, l)
            acc[it, o + self.INTEGRAL, l] += 0.5 * self.h * (acc[it, o + self.PREVIOUS, l] + inverse)
            acc[it, o + self.PREVIOUS, l] = inverse
            thg[l] = th[l] - acc[it, o + self.L, l] * acc[it, o + self.INTEGRAL, l]
        self.sample_inners(acc, it, k, thg, q)


@ti.data_oriented
class Lyapunov(Observer):
    """Largest Lyapunov exponent by Benettin's two-trajectory method (Benettin et al. 1980).

    A shadow trajectory starts at distance d0 from the reference, on the same energy shell and at the
    reference's L (engine.initial.shadow builds it), and is stepped by the same integrator step in the kernel's
    time loop.  Every ``renorm`` samples the phase-space distance d = |(dq, dv)| (Euclidean in the 12
    Cartesian components) is measured, log(d / d0) is added to the sum and the deviation is scaled back
    to d0 along its direction.  The deviation evolves tangent to the E and L level sets, so rescaling
    keeps the shadow at the reference's E and L up to O(d0^2).  lambda = sum / t.
    The log is taken in f32 (SPIR-V has no 64-bit log): ~1e-7 per renormalisation, far below the
    statistical error of lambda.

    With ``snapshots`` (renormalisation counts n_1 < n_2 < ...), the log sum is also copied aside when
    the n_j-th renormalisation is done, so that the running estimate lambda(t_j) = sum(t_j) / t_j of every
    trajectory can be read at the end (a count not reached stays NaN).

    Columns: the shadow state (12), the log sum, then with snapshots the renormalisation count and one
    column per snapshot.  Kernel hooks: :meth:`load_shadow` when a launch starts, :meth:`renormalise` at
    its sample points, :meth:`store_shadow` when it ends; the kernel keeps the shadow in local arrays
    beside the reference and steps both in one lane loop.
    """

    has_shadow = True
    LOG_SUM = 12
    """Column (after the offset) of the sum of log(d / d0)."""
    COUNT = 13
    """Column of the number of renormalisations done (with snapshots)."""
    SNAPSHOT = 14
    """Column of the first snapshot of the log sum."""

    def __init__(self, d0: float, renorm: int, snapshots: tuple[int, ...] = ()):
        if not d0 > 0 or renorm < 1:
            raise ValueError(f"lyapunov d0 must be > 0 and renorm >= 1; got {d0}, {renorm}")
        if list(snapshots) != sorted(set(int(n) for n in snapshots)) or any(n < 1 for n in snapshots):
            raise ValueError(f"lyapunov snapshots must be increasing counts >= 1; got {snapshots}")
        self.d0, self.renorm, self.snapshots = float(d0), int(renorm), tuple(int(n) for n in snapshots)
        self.n_columns = 13 + (1 + len(self.snapshots) if self.snapshots else 0)
        self.real = ti.f64

    @property
    def key(self):
        return ("lyapunov", self.d0, self.renorm, self.snapshots, self.offset)

    def compile_for(self, real) -> None:
        """The precision of the kernel that inlines the hooks."""
        self.real = real

    def initial_columns(self, start):
        from ..initial import shadow

        given = getattr(start, "shadow", None)
        qs, vs = given if given is not None else shadow(start.params, start.q, start.v, self.d0, seed=start.seed,
                                                        first=start.first, total=start.total)
        qs, vs = qs.reshape(-1, 6), vs.reshape(-1, 6)
        columns = {c: qs[:, c] if c < 6 else vs[:, c - 6] for c in range(12)}  # views: no state-sized copy
        columns.update({self.SNAPSHOT + j: np.full(qs.shape[0], np.nan) for j in range(len(self.snapshots))})
        return columns

    @ti.func
    def sample(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
        pass  # the work is done by the hooks below

    @ti.func
    def load_shadow(self, acc: ti.template(), it, l):
        """Positions and velocities of lane l's shadow, from the accumulator columns."""
        return (ti.Vector([ti.cast(acc[it, self.offset + r, l], self.real) for r in ti.static(range(6))]),
                ti.Vector([ti.cast(acc[it, self.offset + 6 + r, l], self.real) for r in ti.static(range(6))]))

    @ti.func
    def store_shadow(self, acc: ti.template(), it, qs: ti.template(), vs: ti.template()):
        for l in range(self.lanes):
            for r in ti.static(range(6)):
                acc[it, self.offset + r, l] = ti.cast(qs[r, l], ti.f64)
                acc[it, self.offset + 6 + r, l] = ti.cast(vs[r, l], ti.f64)

    @ti.func
    def renormalise(self, acc: ti.template(), it, q: ti.template(), v: ti.template(), qs: ti.template(),
                    vs: ti.template()):
        """Benettin step (the kernel calls it at every ``renorm``-th sample): log(d/d0) summed, the
        deviation scaled back to d0."""
        for l in range(self.lanes):
            d2 = ti.cast(0.0, ti.f64)
            for r in ti.static(range(6)):
                d2 += ti.cast((qs[r, l] - q[r, l]) ** 2 + (vs[r, l] - v[r, l]) ** 2, ti.f64)
            d = ti.sqrt(d2)
            acc[it, self.offset + self.LOG_SUM, l] += ti.cast(ti.log(ti.cast(d / self.d0, ti.f32)), ti.f64)
            if ti.static(len(self.snapshots) > 0):
                n = acc[it, self.offset + self.COUNT, l] + 1.0  # exact: whole numbers below 2^53
                acc[it, self.offset + self.COUNT, l] = n
                for j in ti.static(range(len(self.snapshots))):
                    if n == ti.static(float(self.snapshots[j])):
                        acc[it, self.offset + self.SNAPSHOT + j, l] = acc[it, self.offset + self.LOG_SUM, l]
            scale = ti.cast(self.d0 / d, self.real)
            for r in ti.static(range(6)):
                qs[r, l] = q[r, l] + (qs[r, l] - q[r, l]) * scale
                vs[r, l] = v[r, l] + (vs[r, l] - v[r, l]) * scale


@ti.data_oriented
class Series(Observer):
    """A strobed series: every ``stride`` samples theta1 and the ``rows`` position components (the
    plane's six, x1, y1, x2, y2, x3, y3; the sphere's nine, :meth:`on_sphere`) are appended to a
    per-trajectory buffer of ``capacity`` points; the host drains it after each launch
    (:class:`SeriesDrain`; launches are limited so it never overflows) and keeps at most ``max_points``
    of them (None: all).  Columns: fill count, then capacity x (1 + rows) values."""

    needs_drain = True

    def __init__(self, stride: int, capacity: int, max_points: int | None = None, rows: int = 6):
        if stride < 1 or capacity < 1:
            raise ValueError(f"series stride and capacity must be >= 1; got {stride}, {capacity}")
        self.stride, self.capacity, self.rows = int(stride), int(capacity), int(rows)
        self.max_points = None if max_points is None else int(max_points)
        self.width = 1 + self.rows
        self.n_columns = 1 + self.width * self.capacity

    def on_sphere(self) -> "Series":
        """The same series of the spherical kernel's nine position components."""
        return Series(self.stride, self.capacity, self.max_points, rows=9)

    def drain(self, ensemble) -> "SeriesDrain":
        return SeriesDrain(self, ensemble)

    @property
    def key(self):
        return ("series", self.stride, self.capacity, self.rows, self.offset)

    def initial_columns(self, start):
        return {}

    @ti.func
    def sample(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
        if k % self.stride == 0:
            for l in range(self.lanes):
                n = ti.cast(acc[it, self.offset, l], ti.i32)
                if n < self.capacity:
                    col = self.offset + 1 + self.width * n
                    acc[it, col, l] = th[l]
                    for r in ti.static(range(self.rows)):
                        acc[it, col + 1 + r, l] = ti.cast(q[r, l], ti.f64)
                    acc[it, self.offset, l] = n + 1.0


class SeriesDrain(Drain):
    """The kept series on the host: after each launch the filled part of every trajectory's buffer is
    read back and its count reset; points past ``max_points`` are not kept.  ``points()``: (N, points,
    1 + rows), theta1 then the positions; the drained parts are joined once, in place."""

    def __init__(self, kernel: Series, ensemble):
        self.kernel, self.ensemble, self.parts = kernel, ensemble, []

    def launch_limit(self):
        return self.kernel.stride * self.kernel.capacity

    def drain(self):
        """Read the points of the last launch and reset the counts: on the CPU arch in the accumulators'
        own memory (no copy of the whole array there and back), elsewhere through a host copy."""
        ens, k = self.ensemble, self.kernel
        view = host_view(ens._acc)
        acc = view if view is not None else ens._acc.to_numpy()
        n = int(acc[:, k.offset, :].max())
        if n:
            values = acc[:, k.offset + 1: k.offset + 1 + k.width * n, :]
            part = ens.layout.from_lanes(values).reshape(ens.n, n, k.width)
            self.parts.append(part.copy() if np.may_share_memory(part, acc) else part)  # never a view of the device
        acc[:, k.offset, :] = 0.0
        if view is None:
            ens._acc.from_numpy(acc)
        if k.max_points is not None:
            kept = self.points()
            self.parts = [kept[:, : k.max_points]]

    def points(self):
        import numpy as np

        if not self.parts:
            return np.zeros((self.ensemble.n, 0, self.kernel.width))
        if len(self.parts) > 1:
            self.parts = [np.concatenate(self.parts, axis=1)]
        return self.parts[0]

    def restore(self, points, dropped):
        self.parts = [points] if points is not None and points.size else []
