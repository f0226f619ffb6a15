"""Guarded motion among obstacles: see ``core.sim.guarded``."""

from core.sim.guarded import Contact, Obstacle, SimulationResult, simulate

__all__ = ["Contact", "Obstacle", "SimulationResult", "simulate"]
