"""Estimators of stress-stress correlations from particle data."""
