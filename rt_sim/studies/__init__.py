"""Many flights: the thesis's campaign, Monte Carlo dispersions, the Dask engine, and the
recorded-run regression.

``thesis_tables`` (the campaign's tables and the thesis's numbers), ``campaign`` (flying them,
acceptance), ``campaign_report`` (their Markdown, CSV and README files), ``campaign_plots``;
``dispersions`` (the Monte Carlo dispersion file), ``draws`` (a run's draws and scenario),
``montecarlo`` (flying a campaign, its statistics and files); ``plotting`` (matplotlib for
both), ``distributed`` (the engine), ``regress`` (golden recordings)."""
