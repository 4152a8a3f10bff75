"""The Touch's force rating on the forces of simulated assisted trials,
open loop: each trial's recorded positions and velocities stepped through
`ServoLoop` with `device="none"` (the simulator's ideal device) and the
default (`"touch"`), each trial on a cold device and all trials back to
back on one device (a reset between trials keeps the device's heat). The
simulated trial itself ran on the ideal device, so this is the rating's
effect on the forces asked, not on the path or the time.

    python scripts/device_rating_effect.py [FIRST_SEED LAST_SEED]
"""

import sys

import numpy as np

import intent_assist as ia


def mean_ci(x):
    m, s = x.mean(), x.std(ddof=1) / np.sqrt(len(x))
    return f"{m:.3f} [{m - 1.96 * s:.3f}, {m + 1.96 * s:.3f}]"


def main(first=1000, last=1019):
    scene = ia.default_scene()
    session = ia.ServoLoop(scene=scene)
    cold, warm = [], []
    for seed in range(first, last + 1):
        for subject in range(4):
            steps = ia.run_trial(scene, subject, "on", seed=seed)["steps"]
            times = np.arange(len(steps["time"]), dtype=np.int64) * 1_000_000
            args = (times, steps["position"], steps["velocity"])
            ideal = np.hypot(*ia.ServoLoop(scene=scene, device="none").run(*args)["force"].T)
            touch = np.hypot(*ia.ServoLoop(scene=scene).run(*args)["force"].T)
            session.reset()
            in_session = np.hypot(*session.run(*args)["force"].T)
            for rows, forces in ((cold, touch), (warm, in_session)):
                rows.append(((forces < ideal - 1e-3).mean(), np.sqrt((ideal**2).mean()),
                             np.sqrt((forces**2).mean()), (ideal - forces).max()))
    for name, rows in (("each trial on a cold device", cold), ("back to back on one device", warm)):
        r = np.array(rows)
        print(f"{name} ({len(r)} trials, seeds {first}-{last}, subjects 0-3, assistance on):")
        print(f"  share of steps lowered by > 1 mN  {mean_ci(r[:, 0])}")
        print(f"  RMS force, ideal device, N        {mean_ci(r[:, 1])}")
        print(f"  RMS force, the Touch's rating, N  {mean_ci(r[:, 2])}")
        print(f"  largest lowering in a trial, N    median {np.median(r[:, 3]):.2f}, max {r[:, 3].max():.2f}")


if __name__ == "__main__":
    main(*map(int, sys.argv[1:3]))
