"""Rubbers in the Abaqus form (Neo-Hookean, Mooney-Rivlin, Yeoh) and their characteristic wave speeds."""
from detachwave.material.hyperelastic import MooneyRivlin, Yeoh, material_from_config
from detachwave.material.neo_hookean import (
    NeoHookean,
    WaveSpeeds,
    rayleigh_ratio,
    wave_speeds,
)

__all__ = ["MooneyRivlin", "NeoHookean", "WaveSpeeds", "Yeoh", "material_from_config", "rayleigh_ratio",
           "wave_speeds"]
