"""Symbolic mechanics: Lagrangian models, their equations of motion, and generated numeric code."""

from .system import Coordinate, EquationsOfMotion, MechanicalSystem, coordinate, derive

__all__ = ["Coordinate", "EquationsOfMotion", "MechanicalSystem", "coordinate", "derive"]
