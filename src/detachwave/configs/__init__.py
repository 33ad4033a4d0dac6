"""Sweep files of the paper (package data): `detachwave sweep paper_E_sweep.toml -o DIR`."""
