"""The shipped robot and animation files, installed as the package ``player.configs`` (data only)."""
