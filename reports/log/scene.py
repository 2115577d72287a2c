"""The rest of the Foxglove scene: the flown track, the terrain, the CTG layers, the map.

- ``/track`` (SceneUpdate): one line entity per planning step (``track/K``), each
  starting where the previous one ended, so the 3-D panel shows the whole flown
  track growing with the playback at O(step) bytes per step;
- ``/terrain`` (SceneUpdate, once): the ground under the mission as one indexed
  TriangleListPrimitive on a decimated grid (at most ``MAX_POSTS`` per side),
  coloured by height; flat ground is one quad;
- ``/ctg`` (foxglove.Grid): each CTG map as it was computed in flight, one float32
  field per layer (``z_<alt>ft``, time to the goal in s; NaN where blocked or
  unreachable), at the map's coarse spacing (decimated to at most ``MAX_CELLS``
  per side); the 3-D panel colours the grid by the field chosen;
- ``/geojson`` (foxglove.GeoJSON): waypoints, buildings, zones and the operating
  area for the Map panel, sent at the start and after each event.

ENU metres as in :mod:`.foxglove`; nothing here reads a file.
"""

from __future__ import annotations

import json

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.GeoJSON_pb2 import GeoJSON
from foxglove_schemas_protobuf.Grid_pb2 import Grid
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.TriangleListPrimitive_pb2 import TriangleListPrimitive
from foxglove_schemas_protobuf.Vector2_pb2 import Vector2

from ...terrain.ctg import CtgMap
from ...terrain.dem import FlatTerrain
from ...terrain.obstacles import building_footprint, zone_footprint
from ...terrain.world import World
from ..files.features import mission_features
from .foxglove import FRAME, enu_pose, stamp, to_m

MAX_POSTS = 128          # terrain mesh: at most this many posts per side (~32k triangles)
MAX_CELLS = 200          # CTG grid: at most this many cells per side
PAD_FT = 1500.0          # terrain drawn this far around the mission's points and obstacles
TRACK_COLOR = Color(r=1.0, g=0.55, b=0.0, a=1.0)


def area_ft(world: World, pad_ft: float = PAD_FT) -> tuple[float, float, float, float]:
    """(north min, north max, east min, east max) around the start, waypoints and obstacles."""
    m = world.mission
    pts = [(m.start.north_ft, m.start.east_ft)] + [(w.north_ft, w.east_ft) for w in m.waypoints]
    for fp in [building_footprint(b) for b in m.buildings] + [zone_footprint(z) for z in m.no_fly_zones]:
        n0, e0, n1, e1 = fp.bounds
        pts += [(n0, e0), (n1, e1)]
    p = np.asarray(pts, float)
    return (p[:, 0].min() - pad_ft, p[:, 0].max() + pad_ft, p[:, 1].min() - pad_ft,
            p[:, 1].max() + pad_ft)


def track_update(t_s: float, index: int, points_ft: np.ndarray) -> SceneUpdate:
    """One step of the flown track: a line strip through ``points_ft`` (n, 3)."""
    line = LinePrimitive(type=LinePrimitive.Type.LINE_STRIP, pose=enu_pose(0.0, 0.0, 0.0),
                         thickness=3.0, scale_invariant=True, color=TRACK_COLOR,
                         points=[Point3(x=to_m(e), y=to_m(n), z=to_m(u)) for n, e, u in points_ft])
    ent = SceneEntity(timestamp=stamp(t_s), frame_id=FRAME, id=f"track/{index}", lines=[line])
    return SceneUpdate(entities=[ent])


def _ramp(z: np.ndarray) -> np.ndarray:
    """Heights to RGBA: low green through tan to high brown-grey."""
    lo, hi = float(np.nanmin(z)), float(np.nanmax(z))
    s = np.clip((z - lo) / (hi - lo), 0.0, 1.0) if hi > lo else np.zeros_like(z)
    stops = np.array([[0.33, 0.52, 0.30], [0.76, 0.70, 0.50], [0.55, 0.45, 0.38]])
    rgb = np.empty((len(s), 3))
    for c in range(3):
        rgb[:, c] = np.interp(s, [0.0, 0.5, 1.0], stops[:, c])
    return np.column_stack([rgb, np.ones(len(s))])


def terrain_update(world: World, box: tuple[float, float, float, float] | None = None) -> SceneUpdate:
    """The ground under the mission as one indexed triangle mesh (voids left out)."""
    n0, n1, e0, e1 = box or area_ft(world)
    flat = isinstance(world.terrain, FlatTerrain)
    k = 2 if flat else MAX_POSTS
    north, east = np.linspace(n0, n1, k), np.linspace(e0, e1, k)
    nn, ee = np.meshgrid(north, east, indexing="ij")
    z = np.asarray(world.terrain.height_ft(nn, ee, strict=False), float)
    ok = np.isfinite(z)
    idx = np.arange(k * k).reshape(k, k)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    quads = ok[:-1, :-1] & ok[1:, :-1] & ok[1:, 1:] & ok[:-1, 1:]
    # counter-clockwise seen from above in ENU (x east, y north): a -> d -> c, a -> c -> b
    tris = np.concatenate([np.stack([a, d, c], -1)[quads], np.stack([a, c, b], -1)[quads]]).ravel()
    flat_z = np.where(ok, z, 0.0).ravel()
    colors = _ramp(flat_z) if not flat else np.tile([0.75, 0.75, 0.72, 1.0], (k * k, 1))
    mesh = TriangleListPrimitive(
        pose=enu_pose(0.0, 0.0, 0.0),
        points=[Point3(x=to_m(e), y=to_m(n), z=to_m(h)) for n, e, h in zip(nn.ravel(), ee.ravel(), flat_z)],
        colors=[Color(r=r, g=g, b=bl, a=al) for r, g, bl, al in colors],
        indices=[int(i) for i in tris])
    ent = SceneEntity(timestamp=stamp(0.0), frame_id=FRAME, id="terrain", triangles=[mesh])
    return SceneUpdate(entities=[ent])


def ctg_grid(t_s: float, ctg: CtgMap) -> Grid:
    """The map's node costs at its coarse spacing, one float32 field per layer."""
    w = ctg.decomposition.window
    cost = np.full(ctg.decomposition.active.shape, np.nan, np.float32)
    cost[tuple(ctg.lattice_index.T)] = np.where(np.isfinite(ctg.cost_s), ctg.cost_s, np.nan)
    step = w.refine * max(1, int(np.ceil(max(w.ni, w.nj) / (w.refine * MAX_CELLS))))
    sub = cost[:, ::step, ::step]                  # (layers, rows = north, cols = east)
    nl, rows, cols = sub.shape
    # Grid cells run along x (east) first, then y (north): row-major on (north, east)
    data = np.ascontiguousarray(np.moveaxis(sub, 0, -1)).astype("<f4").tobytes()
    fields = [PackedElementField(name=f"z_{z:.0f}ft", offset=4 * k, type=PackedElementField.FLOAT32)
              for k, z in enumerate(w.z_ft)]
    cell = w.fine_ft * step
    origin = enu_pose(w.north0_ft - cell / 2, w.east0_ft - cell / 2, float(np.min(w.z_ft)))
    return Grid(timestamp=stamp(t_s), frame_id=FRAME, pose=origin, column_count=cols,
                cell_size=Vector2(x=to_m(cell), y=to_m(cell)), row_stride=cols * nl * 4, cell_stride=nl * 4,
                fields=fields, data=data)


def geojson(world: World) -> GeoJSON:
    return GeoJSON(geojson=json.dumps({"type": "FeatureCollection", "features": mission_features(world)},
                                      separators=(",", ":")))
