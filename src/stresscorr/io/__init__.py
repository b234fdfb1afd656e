"""Readers of particle data and the package's result files."""
