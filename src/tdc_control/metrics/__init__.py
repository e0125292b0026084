"""Metrics of runs, pure (numpy, scipy): per-joint run metrics (:mod:`.run`, their default
windows in :mod:`.windows`), step-response metrics (:mod:`.step`) and running statistics of
streams (:mod:`.moments`)."""
