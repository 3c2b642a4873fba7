"""Builders for the paper's benchmark problems; each is an ordinary user of the public API."""
