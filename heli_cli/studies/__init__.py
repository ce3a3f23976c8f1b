"""Named studies: a YAML in ``experiments/`` says what to sweep and which tables to export.

``spec`` reads and checks a study file, ``steps`` holds the post-processing steps a
study may name; ``heli experiment NAME`` (``heli_cli.cli.experiment``) runs it.
"""
