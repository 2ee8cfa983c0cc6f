"""Simulators behind one protocol (``beacon.sim.protocol``): the procedural world and the Habitat adapter."""

from beacon.sim.protocol import Episode, Observation, Pose, Simulator

__all__ = ["Episode", "Observation", "Pose", "Simulator"]
