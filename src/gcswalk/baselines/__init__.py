"""Baselines: exact enumeration (always available) and Drake-based path baselines (optional)."""
