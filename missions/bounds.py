"""The bounded quantities every parameter and mission value is typed with.

Values outside them have no physical sense here and would hang (a 1e-9 s step never
advances) or overflow (1e308 ft); docs/guide/mission-files.md, "Bounds and limits".
"""

from __future__ import annotations

from typing import Annotated

from pydantic import ConfigDict, Field

CONFIG = ConfigDict(extra="forbid", allow_inf_nan=False, strict=False)

Ft = Annotated[float, Field(ge=0, le=1_000_000.0)]            # a distance, ft
PosFt = Annotated[float, Field(gt=0, le=1_000_000.0)]
Spacing = Annotated[float, Field(ge=1.0, le=10_000.0)]        # a grid or sample spacing, ft
Fps = Annotated[float, Field(gt=0, le=2_000.0)]               # a speed, ft/s
Fps0 = Annotated[float, Field(ge=0, le=2_000.0)]
Fps2 = Annotated[float, Field(gt=0, le=1_000.0)]              # an acceleration, ft/s^2
Lag = Annotated[float, Field(ge=0.01, le=100.0)]              # a time constant, s
Weight = Annotated[float, Field(ge=0, le=1e6)]
