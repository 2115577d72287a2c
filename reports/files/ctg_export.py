"""Write a CTG map as data: ``ctg.npz`` (grid, costs, axes) and ``ctg.tif``.

In both, blocked lattice points (inside obstacles or below the ground plus
clearance) are NaN. Points that cannot reach the goal are +inf in the NPZ and
-1 in the GeoTIFF (GIS tools handle infinities badly); the GeoTIFF's tags say so.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from ...missions.model import Mission
from ...terrain.ctg import CtgMap
from .outputs import new_file

UNREACHABLE_TIF = -1.0


def _atomic(path: Path) -> Path:
    """A new file of ours beside ``path`` (created exclusively); rename it over ``path`` when written."""
    fd, tmp = new_file(path.parent)
    os.close(fd)
    return tmp


def write_npz(ctg: CtgMap, costs: np.ndarray, mission: Mission, waypoint: str,
              from_ft: np.ndarray, path: Path) -> Path:
    w = ctg.decomposition.window
    tmp = _atomic(path)
    with open(tmp, "r+b") as fh:
        np.savez_compressed(
            fh, north_ft=w.north_ft, east_ft=w.east_ft, z_ft=w.z_ft, cost_s=costs,
            ground_ft=ctg.decomposition.ground_ft, node_xyz_ft=ctg.xyz_ft,
            node_cost_s=ctg.cost_s, node_next=ctg.next_node, node_speed_fps=ctg.speed_fps,
            goal_ft=ctg.goal_ft, from_ft=np.asarray(from_ft, float),
            mission=np.array(mission.name), waypoint=np.array(waypoint),
            frame_proj4=np.array(mission.frame.proj4),
            georeferenced=np.array(mission.frame.georeferenced),
            params_json=np.array(json.dumps(dataclasses.asdict(ctg.params))))
    os.replace(tmp, path)
    return path


def write_geotiff(ctg: CtgMap, costs: np.ndarray, mission: Mission, waypoint: str,
                  path: Path) -> Path:
    """One float32 band per layer, north up, in the mission's local aeqd frame (feet)."""
    import rasterio
    from rasterio.transform import from_origin

    w = ctg.decomposition.window
    f = w.fine_ft
    north_top = w.north0_ft + f * (w.ni - 1)
    # the raster's x is east and y is north, in the local frame's feet
    transform = from_origin(w.east0_ft - f / 2, north_top + f / 2, f, f)
    bands = np.where(np.isinf(costs), UNREACHABLE_TIF, costs)[:, ::-1, :].astype(np.float32)
    tmp = _atomic(path)
    profile = dict(driver="GTiff", width=w.nj, height=w.ni, count=len(w.z_ft), dtype="float32",
                   crs=mission.frame.crs.to_wkt(), transform=transform, nodata=np.nan,
                   compress="deflate")
    with rasterio.Env(GDAL_PAM_ENABLED="NO"), rasterio.open(tmp, "w", **profile) as dst:
        dst.write(bands)
        for k, z in enumerate(w.z_ft, start=1):
            dst.set_band_description(k, f"time to goal (s) at z = {z:.1f} ft MSL")
            dst.update_tags(k, z_ft=f"{z:.3f}")
        dst.update_tags(mission=mission.name, waypoint=waypoint, units="s",
                        unreachable=str(UNREACHABLE_TIF), blocked="nodata (NaN)",
                        georeferenced=str(mission.frame.georeferenced).lower(),
                        goal_ft=",".join(f"{v:.3f}" for v in ctg.goal_ft))
    os.replace(tmp, path)
    return path
