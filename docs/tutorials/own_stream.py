"""OLARFDSSOM on your own stream: on-line subspace clustering of any vectors.

Run from the repository root:  python docs/tutorials/own_stream.py

OLARFDSSOM does not need SEMMAP: it clusters any stream of vectors, one at a time,
creating and removing clusters as it learns. Here the stream comes from three
sources, each defined by a few dimensions only (a *subspace*): in its relevant
dimensions a source's values stay near fixed levels, in the others they are noise.
"""
import numpy as np

from semmap import OLARFDSSOM
from semmap.core.metrics import accuracy, clustering_error, n_clusters

rng = np.random.default_rng(0)
m = 8                                                    # dimensions
sources = {                                              # source -> {dimension: level}
    0: {0: 0.9, 1: 0.8},
    1: {2: 0.85, 3: 0.2, 4: 0.9},
    2: {5: 0.1, 6: 0.9},
}


def sample(source: int) -> np.ndarray:
    """One vector of ``source``: its levels (+ small noise) where relevant, noise elsewhere."""
    x = rng.uniform(0.0, 1.0, m)
    for dim, level in sources[source].items():
        x[dim] = np.clip(level + rng.normal(0.0, 0.02), 0.0, 1.0)
    return x


def train(a_t: float) -> OLARFDSSOM:
    """A model trained on the stream: the sources take turns, in blocks, as the places
    of a robot's tour do. learn_one trains on one vector at a time (river style);
    partial_fit(X) would take a batch. The activation threshold a_t is lower than in
    configuration A (0.988) since these vectors are far noisier than map nodes'."""
    model = OLARFDSSOM(a_t=a_t, lp=0.05, beta=0.02, maxcomp=50, e_b=0.05, e_n=0.005, s=0.08, c=0.03)
    for block in range(30):
        source = block % 3
        for _ in range(40):
            model.learn_one(sample(source))
    return model


model = train(a_t=0.8)

print(f"{model.n_clusters_} clusters after {30 * 40} vectors; ids {model.cluster_ids_.tolist()}")

# Clustering never changes the model: ask at any time (also from another thread).
test_sources = np.repeat([0, 1, 2], 100)
X = np.array([sample(s) for s in test_sources])
found = model.predict(X)
print(f"accuracy {accuracy(test_sources, found):.3f}, clusters used {n_clusters(found)}")

# Each cluster learned which dimensions matter for it: its relevance vector w.
# 1 - CE (equation (20) of docs/method.md) scores clusters over their relevant dimensions
# (w >= 0.5) against the true subspaces.
relevances = dict(zip(model.cluster_ids_.tolist(), model.relevances_))
true_dims = {s: [1 if d in dims else 0 for d in range(m)] for s, dims in sources.items()}
score = clustering_error(test_sources, found, relevances, true_relevances=true_dims)
print(f"1 - CE over the true subspaces: {score:.3f}")
for cluster in sorted(set(found.tolist())):
    members = test_sources[found == cluster]
    relevant = np.flatnonzero(relevances[cluster] >= 0.5).tolist()
    print(f"cluster {cluster}: {members.size} vectors, mostly source {np.bincount(members).argmax()}, "
          f"relevant dimensions {relevant}")

# predict_one for a single vector:
print("a vector of source 2 goes to cluster", model.predict_one(sample(2)))

# A higher activation threshold makes more, smaller clusters. Accuracy barely notices
# (it rewards pure clusters whatever their number); 1 - CE does.
fine = train(a_t=0.9)
found = fine.predict(X)
score = clustering_error(test_sources, found, dict(zip(fine.cluster_ids_.tolist(), fine.relevances_)),
                         true_relevances=true_dims)
print(f"a_t = 0.9: {n_clusters(found)} clusters used, accuracy {accuracy(test_sources, found):.3f}, "
      f"1 - CE {score:.3f}")
