"""The native force-law plugin: C sources here, the built library installed beside them
(`sim/world/plugin.py` loads it)."""
