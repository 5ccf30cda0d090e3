"""What the experiments give, for people: tables (:mod:`semmap.reporting.tables`),
the report (:mod:`semmap.reporting.report`) and figures (:mod:`semmap.reporting.plots`)."""
