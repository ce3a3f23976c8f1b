"""Named studies shipped with heli (YAML files; see heli_cli.studies.spec)."""
