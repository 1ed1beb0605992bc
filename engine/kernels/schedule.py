"""The order in which the lanes of one outer-loop iteration take their steps between two sample points.

Every sub-step of a step has two phases (engine.kernels.integrators.make_phases): *prepare*, which ends
with the spring factors k (L / r - 1) and so with the step's three square roots and three divisions, and
*complete*, the force arithmetic and the updates, additions and multiplications only.  On a CPU the
first goes through the divider, a unit that is not pipelined, and the second through the FMA and add
pipes.

* ``sequential``: each runtime lane loop runs prepare then complete for its lanes.  Measured on a CPU,
  the divider's time and the arithmetic's time then add up (benchmarks/RESULTS.md, "Past the
  divider"); most likely a complete phase's ~50 operations, all waiting on its divisions, fill the
  out-of-order scheduler, so the next lanes' divisions cannot start early.
* ``pipelined``: the work is split into two streams X and Y, and every lane loop does one stream's
  prepare beside the other's complete, which do not depend on each other.  X runs one phase ahead:

      prepare X(0); [complete X(0) | prepare Y(0)]; [prepare X(1) | complete Y(0)]; ...;
      [complete X(last) | prepare Y(last)]; complete Y(last)

  so the divider works on one stream while the pipes work on the other.  The streams are the two
  halves of the lanes, or, with a Lyapunov shadow, the trajectories and their shadows (which keeps the
  kernel half the size, and its compile time with it).  Each half-loop stays a runtime
  loop over lanes, which LLVM vectorises.  A block of n steps costs one unpaired prepare and one
  unpaired complete at its ends (the state must be whole at a sample point), so the gain shrinks at a
  sample stride of 1.

Both schedules do the same operations in the same order for every trajectory, so they give the same
numbers to the bit (tests/test_kernel.py).  Which one is faster depends on the CPU (pipelined 1.5x
faster on one AMD EPYC VM, sequential 1.3x faster on another): an ensemble that names none gets the one
measured faster on its machine (engine.calibration).  ``pipelined`` needs an even number of lanes; on a GPU
(one lane per thread, latency hidden by other warps) the schedule is ``sequential``.
"""
import taichi as ti

SCHEDULES = ("pipelined", "sequential")


def resolve_schedule(schedule: str | None, lanes: int) -> str:
    """The schedule to run: ``schedule`` checked against ``lanes``, or, for None, ``pipelined`` where the
    lanes split into two halves and ``sequential`` where they do not (the ensemble asks
    engine.calibration first on the CPU)."""
    if schedule is None:
        return "pipelined" if lanes >= 2 and lanes % 2 == 0 else "sequential"
    if schedule not in SCHEDULES:
        raise ValueError(f"schedule must be one of {', '.join(SCHEDULES)}; got {schedule!r}")
    if schedule == "pipelined" and (lanes < 2 or lanes % 2):
        raise ValueError(f"the pipelined schedule needs an even number of lanes; got {lanes}")
    return schedule


def make_schedule(schedule: str | None, lanes: int, n_sub: int, size, prepare, complete, has_shadow: bool):
    """``run(n_steps, q, v, a, w, qs, vs, a_s, ws, prm, dt)``: ``n_steps`` steps of every lane of the local
    arrays (q, v, a, w), and of the Lyapunov shadows (qs, vs, a_s, ws) if ``has_shadow``, in the order
    ``schedule`` names (:func:`resolve_schedule`).  The sub-steps are a runtime loop (their sizes from
    ``size``), which keeps the kernel's code, and its compile time, independent of their number."""
    schedule = resolve_schedule(schedule, lanes)
    half = lanes // 2

    @ti.func
    def sequential(n_steps, q: ti.template(), v: ti.template(), a: ti.template(), w: ti.template(),
                   qs: ti.template(), vs: ti.template(), a_s: ti.template(), ws: ti.template(), prm, dt):
        for i in range(n_steps * n_sub):  # sub-step i % n_sub of step i // n_sub
            h = size(i % n_sub, dt)
            for l in range(lanes):  # innermost: vectorised across trajectories
                prepare(h, q, v, a, w, l, prm, dt)
                complete(h, q, v, a, w, l, prm, dt)
                if ti.static(has_shadow):
                    prepare(h, qs, vs, a_s, ws, l, prm, dt)
                    complete(h, qs, vs, a_s, ws, l, prm, dt)

    @ti.func
    def pipelined(n_steps, qx: ti.template(), vx: ti.template(), ax: ti.template(), wx: ti.template(),
                  qy: ti.template(), vy: ti.template(), ay: ti.template(), wy: ti.template(),
                  x0: ti.template(), y0: ti.template(), n: ti.template(), prm, dt):
        """Streams X (lanes x0 .. x0 + n of qx, vx, ax, wx) and Y (y0 .. y0 + n of qy, ...), X a phase ahead."""
        h0 = size(0, dt)
        for l in range(n):
            prepare(h0, qx, vx, ax, wx, x0 + l, prm, dt)
        for i in range(n_steps * n_sub):
            h = size(i % n_sub, dt)
            for l in range(n):
                complete(h, qx, vx, ax, wx, x0 + l, prm, dt)
                prepare(h, qy, vy, ay, wy, y0 + l, prm, dt)
            if i + 1 < n_steps * n_sub:
                h_next = size((i + 1) % n_sub, dt)
                for l in range(n):
                    prepare(h_next, qx, vx, ax, wx, x0 + l, prm, dt)
                    complete(h, qy, vy, ay, wy, y0 + l, prm, dt)
            else:  # Y's last phase runs alone: the state is whole at the sample point
                for l in range(n):
                    complete(h, qy, vy, ay, wy, y0 + l, prm, dt)

    @ti.func
    def run(n_steps, q: ti.template(), v: ti.template(), a: ti.template(), w: ti.template(),
            qs: ti.template(), vs: ti.template(), a_s: ti.template(), ws: ti.template(), prm, dt):
        if ti.static(schedule == "sequential"):
            sequential(n_steps, q, v, a, w, qs, vs, a_s, ws, prm, dt)
        elif ti.static(has_shadow):  # the trajectories beside their shadows
            pipelined(n_steps, q, v, a, w, qs, vs, a_s, ws, 0, 0, lanes, prm, dt)
        else:  # one half of the lanes beside the other
            pipelined(n_steps, q, v, a, w, q, v, a, w, 0, half, half, prm, dt)

    return run
