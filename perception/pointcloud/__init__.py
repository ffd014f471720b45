"""Part pose from a depth image, after the paper's pipeline (Yang et al. 2014, section II-B):
depth to points, 5 mm voxel downsampling, table-plane removal, Euclidean clustering, a PCA
frame as the first guess, ICP against points sampled from the part's mesh, verification by a
normal-weighted point-to-point error. :class:`PartLocator` runs it; a failure raises
:class:`PartNotFound` with the reason.

The geometry is numpy + SciPy (``cKDTree``, sparse connected components): Open3D 0.20 would
add ~630 MB and 63 packages to an install and does not import on a machine without the system
library ``libusb-1.0`` (docs/peg_in_hole.md). This package imports nothing else of chargehand's.
"""

from perception.pointcloud.cloud import depth_to_points, transform_points, voxel_downsample
from perception.pointcloud.locate import LocatorSettings, PartEstimate, PartLocator
from perception.pointcloud.model import PartModel, load_obj_mesh
from perception.pointcloud.types import NotFoundCause, PartNotFound

__all__ = [
    "LocatorSettings",
    "NotFoundCause",
    "PartEstimate",
    "PartLocator",
    "PartModel",
    "PartNotFound",
    "depth_to_points",
    "load_obj_mesh",
    "transform_points",
    "voxel_downsample",
]
