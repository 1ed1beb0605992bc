"""Synthetic inputs with known answers for the claim modules' tests (one test file per claim module)."""
import math

import numpy as np
import pandas as pd

from engine.paper import CONSTVEL
from engine.store import Manifest


def manifest(**settings) -> Manifest:
    return Manifest(study_name="s", run_id="20260101-000000-000000", **settings)


def synthetic_summary(alpha_of_e, d_of_e=lambda e: 0.32 * e, n_per_energy=4, seed=0):
    """Summary rows as the estimators write them: D only where |alpha - 1| <= 0.1."""
    rng = np.random.default_rng(seed)
    e = np.repeat(np.linspace(0.05, 1.5, 30), n_per_energy)
    alpha = np.array([alpha_of_e(x) for x in e]) + 0.01 * rng.standard_normal(e.size)
    d = np.where(np.abs(alpha - 1) <= 0.1, d_of_e(e) * (1 + 0.02 * rng.standard_normal(e.size)), np.nan)
    return pd.DataFrame({"group": np.arange(e.size), "energy": e, "alpha": alpha, "alpha_lo": alpha - 0.05,
                         "alpha_hi": alpha + 0.05, "alpha_sys": 0.01, "rms_turn": 10.0, "D": d, "D_lo": d * 0.96,
                         "D_hi": d * 1.04})


def paper_profile(e):
    return 1.95 if e < 0.35 else (1.5 if e < 0.7 else 1.0)


def constvel_inputs(relative_error=0.0):
    """Shape-mode groups at A1 = 0.1 over three amplitude ratios and twelve phase differences, turning at
    eq. constVel's rate (times 1 + relative_error/sin)."""
    rows, traj = [], []
    for g, (ratio, psi) in enumerate([(r, p) for r in (0.5, 1.0, 2.0) for p in np.arange(12) * np.pi / 6]):
        a1, a2 = 0.1, 0.1 * ratio
        rows.append({"group": g, "amplitude_1": a1, "amplitude_2": a2, "phase_1": psi, "phase_2": 0.0,
                     "amplitude_ratio": ratio})
        rate = CONSTVEL * a1 * a2 * (np.sin(psi) + relative_error)
        traj += [{"group": g, "replica": r, "theta_final": rate * 1000.0, "status": 0} for r in range(2)]
    return pd.DataFrame(rows), pd.DataFrame(traj)


def beating_series(energy, split, weaker=0.5, dt=0.5, T=40_000.0, trajectory=0):
    """theta whose velocity is two lines at sqrt(3/2) -+ split/2 (one line when split is 0)."""
    t = np.arange(0, T, dt)
    w0 = math.sqrt(1.5)
    vel = np.cos((w0 - split / 2) * t) + (weaker * np.cos((w0 + split / 2) * t + 1.0) if split else 0.0)
    theta = np.concatenate([[0.0], np.cumsum(vel) * dt])[:-1]
    return pd.DataFrame({"trajectory": trajectory, "time": t, "theta": theta, "energy": energy})


def kept_series(w: float, speed: float, replicas: int = 4) -> pd.DataFrame:
    """Kept series of two groups: a random walk plus an oscillation at w (a velocity peak and a low-frequency
    slope of -2), and bouts of 100 time units at +-speed (1% slower from replica to replica)."""
    t, frames = np.arange(0, 20_000.0, 0.5), []
    for r in range(replicas):
        walk = np.cumsum(np.random.default_rng(r).standard_normal(t.size)) * 0.05 + 0.3 * np.sin(w * t)
        bouts = speed * (1 - 0.01 * r) * 50 * (2 / np.pi) * np.arcsin(np.sin(2 * np.pi * t / 200))
        for g, theta in enumerate((walk, bouts)):
            frames.append(pd.DataFrame({"group": g, "trajectory": 2 * r + g, "replica": r, "time": t, "theta": theta,
                                        "energy": 0.5 + g}))
    return pd.concat(frames, ignore_index=True)


def atlas_summary(counts: dict[float, dict[str, int]], lam_regular=1e-4, lam_chaotic=0.05) -> pd.DataFrame:
    """A summary with the given number of samples per (energy, kind); ballistic ones regular, with an
    interval of +-0.01 (resolved); "unresolved" ones are chaotic Levy walks at alpha 1.93 whose interval
    reaches into the Levy band (ballistic by alpha, not resolved)."""
    alpha_of = {"ballistic": 2.0, "unresolved": 1.93, "Levy-like": 1.5, "diffusive": 1.0, "non-rotating": 0.1}
    half = {"unresolved": 0.1}
    rows = []
    for e, per in counts.items():
        for regime, n in per.items():
            a, h = alpha_of[regime], half.get(regime, 0.01)
            rows += [dict(energy_target=e, energy=e, alpha=a, alpha_lo=a - h, alpha_hi=a + h, alpha_sys=0.0,
                          rms_turn=0.5 if regime == "non-rotating" else 20,
                          lyapunov=lam_regular if regime in ("ballistic", "non-rotating") else lam_chaotic)] * n
    df = pd.DataFrame(rows)
    return df.assign(group=np.arange(len(df)))
