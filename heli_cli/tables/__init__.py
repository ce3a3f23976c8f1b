"""Sweeps and metric tables: job folders -> one tidy DataFrame -> exports.

``collect`` reads run and sweep folders into one table, ``query`` filters,
selects and aggregates it, ``export`` renders CSV / Parquet / Markdown / LaTeX /
JSON, ``sweep_table`` writes a sweep's ``metrics.parquet``/``metrics.csv``,
``callback`` does that from Hydra, ``resume`` rebuilds a sweep's command line,
``expected`` recomputes a sweep's job list from its ``multirun.yaml``,
``listing`` lists runs and sweeps for ``heli runs``.
"""
