"""The map, shown: one snapshot of a mapper (:mod:`semmap.views.snapshot`) read by
the web page (:mod:`semmap.views.app`), the Foxglove and RViz outputs
(:mod:`semmap.views.viewers`) and ``semmap show`` (:mod:`semmap.views.summary`);
:mod:`semmap.views.live` feeds them while a robot maps."""
