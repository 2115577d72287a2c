"""``ctgplan --help`` loads only the command line: no numeric, geodesy or solver library."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
HEAVY = ("numpy", "scipy", "pyproj", "pydantic", "matplotlib", "ortools", "rasterio", "shapely",
         "mcap", "numba", "yaml")


def test_the_command_line_imports_no_heavy_library_until_a_command_runs():
    code = ("import sys, json; from ctgplan.cli.app import app; "
            "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = set(json.loads(out.stdout))
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))
    # and the help still lists every command with its choices
    help_ = subprocess.run([sys.executable, "-m", "ctgplan.cli", "fly", "--help"],
                           capture_output=True, text=True, check=True).stdout
    assert "scip|highs|cbc|cp-sat" in help_


def test_a_mission_with_small_maps_never_imports_numba(tmp_path):
    # validate builds the city block's CTG maps (small windows: the numpy fill); numba,
    # 0.2 s to import and its disk cache more, is for the large ones only
    code = ("import sys, json; from ctgplan.missions import load_mission; "
            "from ctgplan.planner.validate import validate; from ctgplan.terrain.world import World; "
            f"f = validate(World.from_mission(load_mission({str(EXAMPLES / 'city_block.yaml')!r}))); "
            "print(json.dumps(['numba' in sys.modules, len(f)]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == [False, 0]
