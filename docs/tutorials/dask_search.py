"""Parameter search on a Dask cluster: a Latin Hypercube search spread over Dask workers.

Run from the repository root:  python docs/tutorials/dask_search.py [DATA_DIR] [SAMPLES]
Needs the `distributed` extra:  pip install -e '.[distributed]'

Here the cluster is a LocalCluster of two worker processes on this machine, listening
on 127.0.0.1 only. On a real cluster, start `dask scheduler` on one machine and
`dask worker tcp://SCHEDULER:8786` on the others (every worker must see the data
folder at the same path), and give that address to --scheduler.
"""
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from distributed import LocalCluster

import semmap
from semmap.io.cold import cold_data_dir


def main() -> None:
    data_dir = cold_data_dir(sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] else None)
    samples = int(sys.argv[2]) if len(sys.argv) > 2 else 8
    out = Path(tempfile.mkdtemp(prefix="semmap-search-"))

    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address=None,
                      processes=True) as cluster:
        print("scheduler at", cluster.scheduler_address)
        # Each sample is one configuration drawn from the ranges of docs/method.md (section 6),
        # scored by the all-data protocol (mean 1 - CE over the six conditions, each
        # repeated --repetitions times). Finished samples are appended to OUT/samples.jsonl
        # at once: run the same command again after an interruption and it resumes.
        done = subprocess.run(
            [sys.executable, "-m", "semmap.cli", "search", "--scheduler", cluster.scheduler_address,
             "--samples", str(samples), "--repetitions", "2", "--seed", "0",
             "--data", str(data_dir), "--out", str(out)],
            capture_output=True, text=True, check=True)
        print(done.stdout)

    # The results: results.csv (every sample, best first) and best.json, a configuration
    # file that --config and semmap.get_config accept.
    best = json.loads((out / "best.json").read_text())
    print("best sample:", best["search"])
    config = semmap.get_config(out / "best.json")
    print("its OLARFDSSOM a_t:", round(config.olarfdssom["a_t"], 4), " SEMMAP s_t:", config.semmap["s_t"])
    mapper = semmap.SemanticMapper(out / "best.json")  # ready to map with the best configuration
    print((out / "results.csv").read_text().splitlines()[0])


# Dask starts its worker processes by re-importing this file: the guard keeps them
# from starting clusters of their own.
if __name__ == "__main__":
    main()
