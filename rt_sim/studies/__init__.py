"""Many flights: the thesis's campaign, Monte Carlo dispersions, the Dask engine, and the
recorded-run regression."""
