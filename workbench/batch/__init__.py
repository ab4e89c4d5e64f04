"""Many runs: the batch runner (:mod:`.jobs`: local processes or a Dask cluster), design
studies (:mod:`.study`) and regression suites (:mod:`.regress`). Stands on the engine only."""
