"""Built-in run configurations (TOML)."""
