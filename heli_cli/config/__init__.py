"""Config schemas, their registration with Hydra, and building domain objects."""
