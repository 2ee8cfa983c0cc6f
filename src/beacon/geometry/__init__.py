"""Geometric core: BEV grid, camera maths, scatter ops, BEV pooling, voxelisation, free space, geodesics."""

from beacon.geometry.bev_grid import BEVGrid
from beacon.geometry.bev_pool import bev_pool
from beacon.geometry.camera import VIEW_NAMES, invert_rigid, pixel_rays, project_points, rig, unproject_depth
from beacon.geometry.freespace import freespace_from_depth
from beacon.geometry.geodesic import geodesic_distance
from beacon.geometry.scatter import ScatterBackend, torch_scatter_available
from beacon.geometry.voxelize import Voxels, voxelize

__all__ = [
    "VIEW_NAMES",
    "BEVGrid",
    "ScatterBackend",
    "Voxels",
    "bev_pool",
    "freespace_from_depth",
    "geodesic_distance",
    "invert_rigid",
    "pixel_rays",
    "project_points",
    "rig",
    "torch_scatter_available",
    "unproject_depth",
    "voxelize",
]
