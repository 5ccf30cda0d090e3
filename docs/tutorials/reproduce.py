"""Reproduce the paper: the published evaluation on COLD-semCTG, from Python.

Run from the repository root:  python docs/tutorials/reproduce.py [DATA_DIR] [REPETITIONS]
The data folder defaults to $SEMMAP_DATA, then the user cache (`semmap data download cold`).
"""
import sys

from semmap import get_config
from semmap.experiments import paper as ex
from semmap.io.cold import cold_data_dir, load_cold

data_dir = cold_data_dir(sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] else None)
repetitions = int(sys.argv[2]) if len(sys.argv) > 2 else 30
sequences = load_cold(data_dir)
print(f"{len(sequences)} sequences from {data_dir}")

# A SEMMAP map depends only on the sequence and the SEMMAP parameters, so the cache
# builds each map once and keeps the object vectors it handed to OLARFDSSOM.
cache = ex.MapCache({s.name: s for s in sequences})
config_a, config_b = get_config("A"), get_config("B")

# 1. Topology: the 18 maps of configuration A (published: 695 nodes, 710 edges).
topology = ex.topology(cache, config_a)
print(f"topology: {topology['nodes']} nodes, {topology['edges']} edges, "
      f"{topology['outlier_edges']} suspiciously long edges")
assert (topology["nodes"], topology["edges"]) == (695, 710)

# 2. Comparison with Constante et al. (2013), configuration B: train on sequence 1,
#    then on sequence 2, categorize the nodes of sequence 2.
for pair, result in ex.comparison(cache, config_b).items():
    published = ", ".join(f"{k} {v:.4f}" for k, v in result["published"].items())
    print(f"{pair:24s} accuracy {result['accuracy']:.4f}   (published: {published})")

# 3. All data, configuration A: six train/test conditions, each repeated with its own
#    shuffled training order. "ce" is 1 - CE: higher is better.
all_data = ex.all_data(cache, config_a, repetitions=repetitions, seed=0)
for condition, r in all_data.items():
    if condition != "tests":
        print(f"{condition:24s} 1 - CE {r['ce_mean']:.3f} ({r['ce_std']:.3f})   "
              f"accuracy {r['accuracy_mean']:.3f} ({r['accuracy_std']:.3f})   "
              f"clusters {r['clusters_mean']:.1f}")

# 4. Over time: all 18 sequences in one shuffled order; each is scored right after its
#    own training and again at the end. Learning more must not make it forget.
over_time = ex.over_time(cache, config_a, seed=0)
print(f"over time: 1 - CE similar or better at the end for "
      f"{over_time['ce_similar_or_better']:.0%} of the sequences")
