"""The method itself: models, their persistence and the measures that score them.

* :mod:`~semmap.core.topological_map` -- SEMMAP (:class:`~semmap.TopologicalMap`);
* :mod:`~semmap.core.place_clustering` -- OLARFDSSOM (:class:`~semmap.OLARFDSSOM`);
* :mod:`~semmap.core.categorizers` -- how places are categorized (the paper's way, or with the map's context);
* :mod:`~semmap.core.naming` -- the names people give, and the shortest way to a named place;
* :mod:`~semmap.core.mapper` -- :class:`~semmap.SemanticMapper`, which joins them;
* :mod:`~semmap.core.persistence` -- the model file and its lock;
* :mod:`~semmap.core.metrics` -- accuracy, clustering error, topology;
* :mod:`~semmap.core.config`, :mod:`~semmap.core.validation`, :mod:`~semmap.core.palette`,
  :mod:`~semmap.core.locking` -- parameters, input checks, category colours, model locks.

Nothing here reads files other than model files, draws, or serves: those are the
layers above (docs/architecture.md).
"""
