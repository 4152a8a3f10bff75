"""Scheduling overhead of intent_assist.study: 8 quick experiment runs on a
LocalCluster of 2 single-threaded workers (RAYON_NUM_THREADS = cores / 2
each) against the serial loop of the same 8 ``sim.run_experiment`` calls in
this process (rayon on every core), and against the same runs split over 2
plain processes without Dask (the machine's own scaling from one 2-thread
process to two 1-thread ones). Prints the wall times and the ratios
study / serial (the issue asks for at most 1.15 on a 2-core machine) and
study / plain processes (the scheduling overhead alone).

    python benches/study_overhead.py [--runs 8] [--workers 2]
"""

import argparse
import os
import subprocess
import sys
import time

from dask.distributed import Client, LocalCluster

from intent_assist import sim, study


_PLAIN = "import sys; from intent_assist import sim; [sim.run_experiment(seed=int(s), quick=True) for s in sys.argv[1:]]"


def plain_processes(seeds, workers, share):
    """The same runs split over ``workers`` plain processes, no Dask: the
    machine's own parallel scaling, to separate it from scheduling overhead."""
    env = dict(os.environ, RAYON_NUM_THREADS=share)
    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, "-c", _PLAIN, *map(str, seeds[i::workers])], env=env)
             for i in range(workers)]
    assert all(p.wait() == 0 for p in procs)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1, help="alternate study and serial this many times")
    a = ap.parse_args()
    seeds = list(range(100, 100 + a.runs))
    share = str(max(1, (os.cpu_count() or 1) // a.workers))
    # The cluster's start-up is not part of the study's wall time (a user's cluster is already up).
    with LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0", env={"RAYON_NUM_THREADS": share}) as cluster, \
            Client(cluster) as client:
        client.run(lambda: __import__("intent_assist._intent"))  # workers import the extension once
        print(f"cores {os.cpu_count()}, {a.runs} quick runs, {a.workers} workers (RAYON_NUM_THREADS={share} each),"
              f" load average {os.getloadavg()[0]:.1f}")
        best_study = best_serial = best_plain = float("inf")
        for r in range(a.repeat):
            t0 = time.perf_counter()
            df = study.run({"seeds": seeds, "quick": True}, client=client, progress=False, figures=False)
            t_study = time.perf_counter() - t0
            assert (df["status"] == "ok").all(), df["error"].tolist()
            t0 = time.perf_counter()
            for s in seeds:
                sim.run_experiment(seed=s, quick=True)
            t_serial = time.perf_counter() - t0
            t_plain = plain_processes(seeds, a.workers, share)
            best_study, best_serial = min(best_study, t_study), min(best_serial, t_serial)
            best_plain = min(best_plain, t_plain)
            print(f"[{r}] serial loop {t_serial:6.2f} s ({t_serial / a.runs:.2f} s/run); study {t_study:6.2f} s"
                  f" (mean task {df['wall_s'].mean():.2f} s); {a.workers} plain processes {t_plain:6.2f} s;"
                  f" ratio study/serial {t_study / t_serial:.3f}, study/plain {t_study / t_plain:.3f}")
    print(f"ratio study/serial (best of {a.repeat}) {best_study / best_serial:.3f}")
    print(f"ratio study/plain processes (best of {a.repeat}, the scheduling overhead alone) {best_study / best_plain:.3f}")


if __name__ == "__main__":
    main()
