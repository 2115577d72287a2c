"""Write a CTG map as data: ``ctg.npz`` (grid, costs, axes) and ``ctg.tif``.

The NPZ holds the lattice as computed, in the mission's local frame (feet):
blocked points (inside obstacles or below the ground plus clearance) NaN, points
that cannot reach the goal +inf. The GeoTIFF is for GIS tools: one band per
layer in seconds (band units ``s``), in a CRS they know (default the UTM zone of
the mission's origin, an EPSG code, resampled nearest-neighbour at the
lattice's spacing in metres; or the local frame itself), and one nodata value
(-1) for both blocked and unreachable points.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from ...missions.errors import InputError
from ...missions.geodesy import M_PER_FT
from ...missions.model import Mission
from ...terrain.ctg import CtgMap
from .outputs import new_file

NODATA_TIF = -1.0


def utm_epsg(lat_deg: float, lon_deg: float) -> int:
    """The EPSG code of the WGS 84 UTM zone holding (lat, lon)."""
    from pyproj.aoi import AreaOfInterest
    from pyproj.database import query_utm_crs_info

    infos = query_utm_crs_info(datum_name="WGS 84", area_of_interest=AreaOfInterest(
        lon_deg, lat_deg, lon_deg, lat_deg))
    if infos:
        return int(infos[0].code)
    zone = int((lon_deg + 180.0) // 6.0) % 60 + 1
    return (32600 if lat_deg >= 0 else 32700) + zone


def target_crs(mission: Mission, crs: str) -> str | None:
    """``crs`` ('utm', 'local' or an authority code such as EPSG:32611) for ``mission``; None:
    the local frame itself (also for missions without a real origin)."""
    from pyproj import CRS

    if crs == "local" or not mission.frame.georeferenced:
        return None
    if crs == "utm":
        return f"EPSG:{utm_epsg(mission.frame.lat_deg, mission.frame.lon_deg)}"
    try:
        return CRS.from_user_input(crs).to_string()
    except Exception as exc:  # noqa: BLE001 - pyproj raises its own CRSError and others
        raise InputError(f"--crs {crs!r}: not a coordinate reference system ({exc})") from None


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
                  path: Path, crs: str = "utm") -> Path:
    """One float32 band per layer (seconds to the goal), north up, in ``crs``
    (:func:`target_crs`); -1 where there is none (blocked or unreachable)."""
    import rasterio
    from rasterio.transform import from_origin

    w = ctg.decomposition.window
    f = w.fine_ft
    north_top = w.north0_ft + f * (w.ni - 1)
    # the raster's x is east and y is north, in the local frame's feet
    transform = from_origin(w.east0_ft - f / 2, north_top + f / 2, f, f)
    bands = np.where(np.isfinite(costs), costs, NODATA_TIF)[:, ::-1, :].astype(np.float32)
    dst_crs = target_crs(mission, crs)
    src_crs = mission.frame.crs.to_wkt()
    if dst_crs is not None:
        bands, transform = _reprojected(bands, transform, src_crs, dst_crs, f * M_PER_FT)
    tmp = _atomic(path)
    profile = dict(driver="GTiff", width=bands.shape[2], height=bands.shape[1], count=len(w.z_ft),
                   dtype="float32", crs=dst_crs or src_crs, transform=transform, nodata=NODATA_TIF,
                   compress="deflate")
    with rasterio.Env(GDAL_PAM_ENABLED="NO"), rasterio.open(tmp, "w", **profile) as dst:
        dst.write(bands)
        dst.units = tuple("s" for _ in w.z_ft)
        for k, z in enumerate(w.z_ft, start=1):
            dst.set_band_description(k, f"time to goal (s) at z = {z:.1f} ft MSL")
            dst.update_tags(k, z_ft=f"{z:.3f}")
        dst.update_tags(mission=mission.name, waypoint=waypoint, units="s",
                        nodata="blocked (inside an obstacle or too low) or unreachable",
                        georeferenced=str(mission.frame.georeferenced).lower(),
                        goal_ft=",".join(f"{v:.3f}" for v in ctg.goal_ft),
                        frame="local frame (ft)" if dst_crs is None else f"{dst_crs}, resampled "
                        "nearest-neighbour from the local frame")
    os.replace(tmp, path)
    return path


def _reprojected(bands: np.ndarray, transform, src_crs: str, dst_crs: str, res_m: float):
    """``bands`` on the grid of ``dst_crs`` at ``res_m``, nearest-neighbour (costs are not
    averaged across an obstacle's edge)."""
    from rasterio.transform import array_bounds
    from rasterio.warp import Resampling, calculate_default_transform, reproject

    n, height, width = bands.shape
    west, south, east, north = array_bounds(height, width, transform)
    dst_transform, dst_w, dst_h = calculate_default_transform(
        src_crs, dst_crs, width, height, west, south, east, north, resolution=res_m)
    out = np.full((n, dst_h, dst_w), NODATA_TIF, np.float32)
    reproject(bands, out, src_transform=transform, src_crs=src_crs, dst_transform=dst_transform,
              dst_crs=dst_crs, src_nodata=NODATA_TIF, dst_nodata=NODATA_TIF,
              resampling=Resampling.nearest)
    return out, dst_transform
