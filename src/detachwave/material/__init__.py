"""Compressible Neo-Hookean material (Abaqus form) and its characteristic wave speeds."""
from detachwave.material.neo_hookean import (
    NeoHookean,
    WaveSpeeds,
    rayleigh_ratio,
    wave_speeds,
)

__all__ = ["NeoHookean", "WaveSpeeds", "rayleigh_ratio", "wave_speeds"]
