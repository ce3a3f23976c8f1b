"""Sweeps and metric tables: job folders -> one tidy DataFrame -> exports.

``collect`` reads run and sweep folders, ``query`` filters, selects and
aggregates, ``export`` renders CSV / Parquet / Markdown / LaTeX / JSON,
``resume`` rebuilds a sweep's command line, ``callback`` writes a sweep's table
from Hydra. Nothing here imports pandas at module import time except
``collect``, ``query`` and ``export``.
"""
