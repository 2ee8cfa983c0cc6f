"""The embedded procedural indoor world: houses, furniture, pedestrians, a torch ray caster, instructions."""

from beacon.sim.procedural.simulator import ProceduralSimulator

__all__ = ["ProceduralSimulator"]
