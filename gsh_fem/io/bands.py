"""A shear band read off a field sampled on horizontal rows: where it runs, its angle and width.

Numbers in, numbers out (no mesh): ``values[i, j]`` is a measure of the shearing (the shear rate
v_s, or T_g) at (x[j], y[i]). In each row the band is the peak, where it stands out (the peak at
least ``contrast`` times the row's median); its centre is the half-maximum midpoint and its
width along the row the distance between the half-maximum crossings above the row's median
(linear interpolation; a crossing beyond the sample's edge ends the row's reading; values that
are not finite, points outside the body, are left out). Rows that stand out less than half as
much as the median row are dropped (a fainter second band elsewhere). A straight line
x = a + b y through the centres gives the angle from the vertical (the major compression
axis of a biaxial test), atan(b); the width normal to the band is the median row width times
cos(angle). Coulomb's band makes 45 - phi/2 with the major principal axis, Roscoe's 45 - psi/2.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class Band:
    """A straight band: angle from the vertical (deg, positive when it leans to +x going up),
    width normal to it (m), its centre line x = x0 + slope y, how many rows saw it (from y_low
    to y_high), the rms distance of the row centres from the line (m), and the peak-to-median
    contrast."""

    angle_deg: float
    width: float
    x0: float
    slope: float
    rows: int
    misfit: float
    contrast: float
    y_low: float
    y_high: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


AT_WALL = 0.9  # a wall band's value at the wall, at least this share of its peak


def _crossing(x: np.ndarray, v: np.ndarray, k: int, level: float, step: int) -> float | None:
    """x where v falls through ``level`` walking from the peak k in direction step (None: not
    before the edge)."""
    j = k
    while 0 <= j + step < len(x):
        if v[j + step] < level:
            a, b = v[j], v[j + step]
            return float(x[j] + (x[j + step] - x[j]) * (a - level) / (a - b))
        j += step
    return None


def _peak(x: np.ndarray, v: np.ndarray, contrast: float) -> tuple | None:
    """The row's finite points (x, v), the peak's half-maximum crossings above the median on its
    left and right (None: not before the row's end) and its peak/median; None when it does not
    stand out (or fewer than three points are finite)."""
    inside = np.isfinite(v)
    x, v = np.asarray(x)[inside], np.asarray(v)[inside]
    if len(v) < 3:
        return None
    k = int(np.argmax(v))
    base = float(np.median(v))
    if not v[k] > contrast * max(base, 1e-300):
        return None
    level = 0.5 * (v[k] + base)
    peak = float(v[k] / max(base, 1e-300))
    return x, v, _crossing(x, v, k, level, -1), _crossing(x, v, k, level, +1), peak


def row_reading(x: np.ndarray, v: np.ndarray, contrast: float = 3.0) -> tuple[float, float, float] | None:
    """(centre, width along the row, peak/median) of the peak of one row, None without a band.
    Points where v is not finite (outside the body: a row of a bounding box across a bulged or
    dented sample) are left out."""
    found = _peak(x, v, contrast)
    if found is None or found[2] is None or found[3] is None:
        return None
    _, _, left, right, peak = found
    return 0.5 * (left + right), right - left, peak


def wall_reading(x: np.ndarray, v: np.ndarray, contrast: float = 3.0) -> tuple[int, float, float] | None:
    """A band against an end of the row (a wall): (which end, -1 at x[0] or +1 at x[-1]; its
    width; peak/median), None when the peak does not stand out or the profile falls through
    the half-maximum level on both sides of it (a band inside: ``row_reading``) or on neither.
    A band at a wall where the strain's gradient has no double traction (du/dn = 0) is half of
    a band inside the body mirrored at the wall, so its width is twice the distance from the
    wall to the half-maximum crossing above the median: the same measure as ``row_reading``'s.
    The band must peak at the wall (v there at least ``AT_WALL`` of the peak): a band centred
    near the wall, cut by it, is not one."""
    found = _peak(x, v, contrast)
    if found is None:
        return None
    x, v, left, right, peak = found
    top = float(v.max())
    if left is None and right is not None and v[0] >= AT_WALL * top:
        return -1, 2 * (right - float(x[0])), peak
    if right is None and left is not None and v[-1] >= AT_WALL * top:
        return +1, 2 * (float(x[-1]) - left), peak
    return None


def straight_band(x: np.ndarray, y: np.ndarray, values: np.ndarray, contrast: float = 3.0) -> Band | None:
    """The band through the rows (``values`` of shape (len(y), len(x))), None if fewer than
    three rows see one. Rows whose peak stands out less than half as much as in the median row
    are left out: a fainter second band (a conjugate one, or the start of one at a dent) in
    other rows would bend the line."""
    readings = [(yi, row_reading(x, values[i], contrast)) for i, yi in enumerate(y)]
    seen = [(yi, r) for yi, r in readings if r is not None]
    if seen:
        typical = float(np.median([r[2] for _, r in seen]))
        seen = [(yi, r) for yi, r in seen if r[2] >= 0.5 * typical]
    if len(seen) < 3:
        return None
    ys = np.array([yi for yi, _ in seen])
    centres = np.array([r[0] for _, r in seen])
    widths = np.array([r[1] for _, r in seen])
    slope, x0 = np.polyfit(ys, centres, 1)
    misfit = float(np.sqrt(np.mean((centres - (x0 + slope * ys)) ** 2)))
    angle = math.atan(slope)
    return Band(
        angle_deg=math.degrees(angle),
        width=float(np.median(widths)) * math.cos(angle),
        x0=float(x0),
        slope=float(slope),
        rows=len(seen),
        misfit=misfit,
        contrast=float(np.median([r[2] for _, r in seen])),
        y_low=float(ys.min()),
        y_high=float(ys.max()),
    )
