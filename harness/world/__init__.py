"""Worlds: floor plans (walls, boxes, pillars, floor, ceiling), their file format and collisions."""

from harness.world.collision import Hit, clearance
from harness.world.floorplan import load_world, parse_world
from harness.world.model import Box, Material, Pillar, Wall, World, WorldError

__all__ = ["Box", "Hit", "clearance", "Material", "Pillar", "Wall", "World", "WorldError", "load_world",
           "parse_world"]
