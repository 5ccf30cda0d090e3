"""Data in: the COLD-semCTG benchmark (:mod:`semmap.io.cold`), one ARFF reader
(:mod:`semmap.io.arff`) and a robot's recordings (:mod:`semmap.io.sources`)."""
